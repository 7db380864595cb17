"""A log step's MCAP message records from one byte template (the flight log's fast path).

A dynarm log writes one message per channel per control step (31 on a flight simulation), and
almost all of them have a fixed layout: their bytes are constants (CDR headers, frame ids, joint
names, lengths) around the step's stamp and float64 values. :class:`StepTemplate` finds that
layout once, from the writer's own encoders, and then builds a step's records with one
``concatenate`` of the record's values and one scatter into a copy of the template, instead of
calling every channel's encoder (~2–3 µs each) and appending each message on its own.

How the layout is found, for each channel encoder ``emit(stamp, record)``:

* it is run on the first record with every float field replaced by distinct sentinel values
  (huge doubles whose 8 bytes occur nowhere else) and a sentinel stamp: where the sentinels land
  are the value and stamp slots;
* a channel whose bytes change when the record's other fields change (``status``,
  ``active_limits``, ``flagged``: the diagnostic status), or whose length changes, or whose
  template does not reproduce the encoder's output on the real record and on a random one, stays
  *dynamic*: it is encoded by its own encoder. When its bytes depend on those other fields
  alone (not on the stamp or the values, checked on the probes), they are kept per their
  values (:data:`MEMO_SIZE`): a run has few distinct statuses.

The records are appended to the MCAP writer's open chunk exactly as
:class:`~dynarm_cli.log.mcap_fast.ChunkAppender` does (message indices, statistics; the file is
byte for byte the same, ``tests/test_flight_loop.py``). A step that does not fit the open chunk
is left to the caller's ordinary path (:meth:`StepTemplate.append` returns ``False``).
"""

from __future__ import annotations

import dataclasses
import operator
import struct
from collections.abc import Callable
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray

from dynarm_cli.log.mcap_fast import OP_MESSAGE, ChunkAppender

Emit = Callable[[bytes, Any], bytes]
_HEADER = struct.Struct("<BQHIQQ")  # opcode, length, channel, sequence, log time, publish time
_STEP_FIELDS = struct.Struct("<IQQ")  # sequence, log time, publish time (the header's tail)
_HEADER_TAIL = 11  # the step fields start after opcode (1), length (8), channel (2)
_STAMP_PROBE = bytes(range(0xC1, 0xC9))
_STAMP = struct.Struct("<iI")
#: Distinct messages kept per memoised dynamic channel (then the memo starts again).
MEMO_SIZE = 256


def _sentinels(count: int) -> NDArray[np.float64]:
    """``count`` distinct doubles near 2¹⁰⁰⁰ (exponent bytes 0x7E7x: absent from CDR constants)."""
    return np.ldexp(1.0 + (np.arange(count, dtype=float) + 1.0) * 2.0**-30, 1000)


def _mutated(value: Any) -> Any:
    """A different value of the same kind, for a non-float field (None when there is none)."""
    if isinstance(value, bool):
        return not value
    if isinstance(value, str):
        return value + "~"
    if isinstance(value, tuple):
        return (*value, "~")
    if isinstance(value, int):
        return value + 1
    return None


@njit(cache=True, nogil=True)
def scatter_bytes(
    template: NDArray[np.uint8],
    dst: NDArray[np.intp],
    src: NDArray[np.intp],
    source: NDArray[np.uint8],
) -> NDArray[np.uint8]:
    """A copy of ``template`` with ``out[dst[i]] = source[src[i]]`` (numpy's fancy-index
    scatter of a few thousand bytes, ~4 µs, in one loop)."""
    out = template.copy()
    for i in range(dst.shape[0]):
        out[dst[i]] = source[src[i]]
    return out


class StepTemplate:
    """The static messages of a log step as one template, the dynamic ones by their encoders."""

    def __init__(
        self,
        fields: list[tuple[str, bool]],
        template: NDArray[np.uint8],
        dst: NDArray[np.intp],
        src: NDArray[np.intp],
        static_ids: list[int],
        static_offsets: list[int],
        dynamic: list[tuple[int, int, Emit]],
        keys: list[str],
        memo: list[bool],
        source_size: int,
    ) -> None:
        self._fields = fields  # (name, is_array) in value order
        self._template = template
        self._dst, self._src = dst, src
        self._static_ids = static_ids
        self._static_offsets = static_offsets  # of each static record in the template
        self._dynamic = dynamic  # (position among all messages, channel id, encoder)
        #: the record's non-float fields; a dynamic message that depends on them alone (not on
        #: the stamp or the values: the diagnostic status) is kept per their values
        self._keys = keys
        self._memo = memo
        self._memos: list[dict[tuple[Any, ...], bytes]] = [{} for _ in dynamic]
        self._order = self._message_order()
        self._source_size = source_size  # bytes of a step's source: values, stamp, header tail
        # the per-step source is built in place: every field fetched in one call, the values
        # concatenated into a float64 view of one preallocated buffer
        self._getter = operator.attrgetter(*[name for name, _ in fields])
        self._is_array = [is_array for _, is_array in fields]
        self._source_buf = np.zeros(source_size, dtype=np.uint8)
        self._values_end = source_size - _STAMP.size - _STEP_FIELDS.size
        self._source_values = self._source_buf[: self._values_end].view(np.float64)

    # -- finding the layout --------------------------------------------------------------------

    @classmethod
    def build(cls, emitters: list[tuple[int, Emit]], rec: Any) -> StepTemplate | None:
        """The template of ``emitters`` found on ``rec`` (a dataclass record); ``None`` when no
        channel has a fixed layout."""
        fields: list[tuple[str, bool]] = []
        sizes: list[int] = []
        for f in dataclasses.fields(rec):
            value = getattr(rec, f.name)
            if type(value) is np.ndarray and value.dtype == np.float64:
                fields.append((f.name, True))
                sizes.append(value.size)
            elif type(value) is float:
                fields.append((f.name, False))
                sizes.append(1)
        starts = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
        sentinels = _sentinels(int(starts[-1]))
        probe = dataclasses.replace(
            rec,
            **{
                name: (
                    sentinels[starts[k] : starts[k + 1]].reshape(getattr(rec, name).shape)
                    if is_array
                    else float(sentinels[starts[k]])
                )
                for k, (name, is_array) in enumerate(fields)
            },
        )
        changes = {
            f.name: _mutated(getattr(rec, f.name))
            for f in dataclasses.fields(rec)
            if (f.name, True) not in fields and (f.name, False) not in fields
        }
        mutated = dataclasses.replace(rec, **{k: v for k, v in changes.items() if v is not None})
        rng = np.random.default_rng(0)
        other = dataclasses.replace(
            rec,
            **{
                name: (
                    rng.normal(size=getattr(rec, name).shape) if is_array else float(rng.normal())
                )
                for name, is_array in fields
            },
        )
        stamp, other_stamp = _STAMP.pack(1, 2), _STAMP.pack(123456, 789)
        patterns = {sentinels[i : i + 1].tobytes(): i for i in range(sentinels.size)}
        template_parts: list[bytes] = []
        dst: list[NDArray[np.intp]] = []
        src: list[NDArray[np.intp]] = []
        static_ids: list[int] = []
        static_offsets: list[int] = []
        dynamic: list[tuple[int, int, Emit]] = []
        n_values = 8 * int(starts[-1])
        offset = 0
        for position, (channel_id, emit) in enumerate(emitters):
            layout = cls._layout(emit, rec, probe, mutated, stamp, patterns)
            if layout is not None:
                msg, slots = layout
                record = _HEADER.pack(OP_MESSAGE, 22 + len(msg), channel_id, 0, 0, 0) + msg
                d = np.array([offset + 31 + p for p, _ in slots], dtype=np.intp)
                # the step's source bytes: the values (8 each), the stamp (8), the header tail
                s = np.array([n_values + b if v < 0 else 8 * v + b for _, (v, b) in slots],
                             dtype=np.intp)  # fmt: skip
                tail = offset + _HEADER_TAIL + np.arange(_STEP_FIELDS.size, dtype=np.intp)
                d = np.concatenate([d, tail])
                s = np.concatenate([s, n_values + 8 + np.arange(_STEP_FIELDS.size)])
                check = cls._fill(record, d - offset, s, fields, rec, stamp)
                other_check = cls._fill(record, d - offset, s, fields, other, other_stamp)
                head = _HEADER.pack(OP_MESSAGE, 22 + len(msg), channel_id, 0, 0, 0)
                if check == head + emit(stamp, rec) and other_check == head + emit(
                    other_stamp, other
                ):
                    template_parts.append(record)
                    dst.append(d)
                    src.append(s)
                    static_ids.append(channel_id)
                    static_offsets.append(offset)
                    offset += len(record)
                    continue
            dynamic.append((position, channel_id, emit))
        if not static_ids:
            return None
        keys = [f.name for f in dataclasses.fields(rec) if f.name in changes]
        memo = [
            emit(stamp, rec) == emit(other_stamp, probe) == emit(_STAMP_PROBE, other)
            for _, _, emit in dynamic
        ]
        template = np.frombuffer(b"".join(template_parts), dtype=np.uint8).copy()
        source_size = n_values + 8 + _STEP_FIELDS.size
        return cls(
            fields, template, np.concatenate(dst), np.concatenate(src), static_ids,
            static_offsets, dynamic, keys, memo, source_size,
        )  # fmt: skip

    @staticmethod
    def _layout(
        emit: Emit,
        rec: Any,
        probe: Any,
        mutated: Any,
        stamp: bytes,
        patterns: dict[bytes, int],
    ) -> tuple[bytes, list[tuple[int, tuple[int, int]]]] | None:
        """(probe message, [(byte position, (value index or −1 for the stamp, byte))]), or None
        for a dynamic channel."""
        real = emit(stamp, rec)
        if emit(stamp, mutated) != real:
            return None
        msg = emit(_STAMP_PROBE, probe)
        if len(msg) != len(real):
            return None
        slots: list[tuple[int, tuple[int, int]]] = []
        p = 0
        while p <= len(msg) - 8:
            chunk = msg[p : p + 8]
            if chunk == _STAMP_PROBE:
                slots.extend((p + b, (-1, b)) for b in range(8))
                p += 8
            elif chunk in patterns:
                slots.extend((p + b, (patterns[chunk], b)) for b in range(8))
                p += 8
            else:
                p += 1
        return msg, slots

    @staticmethod
    def _fill(
        record: bytes,
        dst: NDArray[np.intp],
        src: NDArray[np.intp],
        fields: list[tuple[str, bool]],
        rec: Any,
        stamp: bytes,
    ) -> bytes:
        """``record`` with the slots of ``rec``'s values and ``stamp`` (sequence and times 0)."""
        source = StepTemplate._source(fields, rec, stamp, _STEP_FIELDS.pack(0, 0, 0))
        out = np.frombuffer(record, dtype=np.uint8).copy()
        out[dst] = source[src]
        return out.tobytes()

    @staticmethod
    def _source(
        fields: list[tuple[str, bool]], rec: Any, stamp: bytes, step_fields: bytes
    ) -> NDArray[np.uint8]:
        """The step's source bytes: every value (float64, in ``fields`` order), the stamp, the
        record headers' tail (sequence, log and publish times)."""
        values = np.concatenate(
            [
                getattr(rec, name) if is_array else (getattr(rec, name),)
                for name, is_array in fields
            ],
            axis=None,
            dtype=np.float64,
        )
        return np.concatenate(
            [values.view(np.uint8), np.frombuffer(stamp + step_fields, dtype=np.uint8)]
        )

    def _message_order(self) -> tuple[list[tuple[int, int]], list[int], list[int]]:
        """(every message's (channel id, record length) in the encoders' order, the index of
        each dynamic message in that list, the template byte where each dynamic one goes)."""
        lengths = np.diff([*self._static_offsets, self._template.size]).tolist()
        dyn_at = {position: k for k, (position, _, _) in enumerate(self._dynamic)}
        records: list[tuple[int, int]] = []
        slots: list[int] = []
        cuts: list[int] = []
        static = 0
        for position in range(len(self._static_ids) + len(self._dynamic)):
            if position in dyn_at:
                slots.append(len(records))
                records.append((self._dynamic[dyn_at[position]][1], 0))
                cuts.append(
                    self._static_offsets[static] if static < len(self._static_ids)
                    else int(self._template.size)
                )  # fmt: skip
            else:
                records.append((self._static_ids[static], int(lengths[static])))
                static += 1
        return records, slots, cuts

    @property
    def dynamic_channels(self) -> list[int]:
        """Channel ids encoded by their own encoders every step."""
        return [channel_id for _, channel_id, _ in self._dynamic]

    # -- per step ------------------------------------------------------------------------------

    def append(self, appender: ChunkAppender, rec: Any, stamp: bytes, t_ns: int, seq: int) -> bool:
        """Append the step's messages to the writer's open chunk, as
        :meth:`~dynarm_cli.log.mcap_fast.ChunkAppender.add_messages` would; ``False`` (nothing
        written) when they do not all fit the chunk."""
        got = self._getter(rec)
        if len(self._is_array) == 1:
            got = (got,)
        values = [v if is_array else (v,) for v, is_array in zip(got, self._is_array, strict=True)]
        source = self._source_buf
        try:
            np.concatenate(values, axis=None, out=self._source_values, casting="same_kind")
        except ValueError:  # another number of values (the message below), or not floats
            count = sum(np.size(v) for v in values)
            if count == self._source_values.size:
                raise
            sizes = {name: np.size(getattr(rec, name)) for name, _ in self._fields}
            raise ValueError(
                f"StepRecord at t={rec.t}: its float fields hold {count} values, "
                f"the log started with {self._source_values.size} (sizes now: {sizes})"
            ) from None
        source[self._values_end :] = np.frombuffer(
            stamp + _STEP_FIELDS.pack(seq, t_ns, t_ns), dtype=np.uint8
        )
        static = scatter_bytes(self._template, self._dst, self._src, source).tobytes()
        records, slots, cuts = self._order
        if not slots:
            return appender.add_records(static, records, t_ns)
        records = records.copy()
        parts, start = [], 0
        key: tuple[Any, ...] | None = tuple([getattr(rec, name) for name in self._keys])
        try:
            hash(key)
        except TypeError:  # an unhashable field value (a list): no memo this step
            key = None
        for k, (_, channel_id, emit) in enumerate(self._dynamic):
            if key is not None and self._memo[k]:
                memos = self._memos[k]
                data = memos.get(key)
                if data is None:
                    if len(memos) >= MEMO_SIZE:
                        memos.clear()
                    data = memos[key] = emit(stamp, rec)
            else:
                data = emit(stamp, rec)
            record = _HEADER.pack(OP_MESSAGE, 22 + len(data), channel_id, seq, t_ns, t_ns) + data
            records[slots[k]] = (channel_id, len(record))
            parts.append(static[start : cuts[k]])
            parts.append(record)
            start = cuts[k]
        parts.append(static[start:])
        return appender.add_records(b"".join(parts), records, t_ns)
