"""A log step's MCAP message records from one byte template (the flight log's fast path).

A dynarm log writes one message per channel per control step (31 on a flight simulation), and
almost all of them have a fixed layout: their bytes are constants (CDR headers, frame ids, joint
names, lengths) around the step's stamp and float64 values. :class:`StepTemplate` finds that
layout once, from the writer's own encoders, and then writes a step's records with one ``join``
of the record's float64 arrays (checked by shape and dtype), one ``struct`` pack of its float
fields, stamp and header tail, and one compiled call
(:func:`~dynarm_cli.log.chunk_store.put_step`: the template's records and the value runs copied
straight into the open chunk), instead of calling every channel's encoder (~2–3 µs each) and
appending each message on its own.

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

The records go to a :class:`~dynarm_cli.log.chunk_store.ChunkStore` (the open chunk in numpy)
as ``Writer.add_message`` would put them (message indices, statistics, the chunk cut; the file is
byte for byte the same, ``tests/test_flight_loop.py``, ``tests/test_log_compression.py``). A
record whose arrays are not the first step's (another shape or dtype, a list) is left to the
caller's ordinary path (:meth:`StepTemplate.put` returns ``False``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import operator
import struct
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dynarm_cli.log.chunk_kernels import put_step
from dynarm_cli.log.chunk_store import ChunkStore
from dynarm_cli.log.mcap_fast import OP_MESSAGE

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


_SHAPE = operator.attrgetter("shape")
_DTYPE = operator.attrgetter("dtype")
_NO_BYTES = np.zeros(0, dtype=np.uint8)


def _no_scalars(_rec: Any) -> tuple[()]:
    return ()


def _getter(names: list[str]) -> Callable[[Any], tuple[Any, ...]]:
    """``rec -> tuple of its fields`` (a tuple for one or no name too)."""
    if not names:
        return _no_scalars
    get = operator.attrgetter(*names)
    if len(names) == 1:
        return lambda rec: (get(rec),)
    return get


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
        # the per-step source: the float64 arrays' bytes (one join), the float fields, the
        # stamp and the header tail; the arrays are checked by shape and dtype (two maps)
        names = [name for name, is_array in fields if is_array]
        scalar_names = [name for name, is_array in fields if not is_array]
        self._arrays = _getter(names)
        self._scalars = _getter(scalar_names)
        self._tail = struct.Struct(
            f"<{len(scalar_names)}d{_STAMP.format[1:]}{_STEP_FIELDS.format[1:]}"
        )
        self._shapes: list[tuple[int, ...]] = []
        self._dtypes = [np.dtype(np.float64)] * len(names)
        self._keys_of = _getter(keys)
        self._memo_all = bool(dynamic) and all(memo)
        self._memo_records: dict[tuple[Any, ...], tuple[NDArray[np.uint8], Any, int]] = {}
        self._plan = np.zeros((0, 4), dtype=np.int64)
        self._runs = np.zeros((0, 4), dtype=np.int64)
        self._dynamic_rows = np.zeros(0, dtype=np.intp)
        self._plan_ends: Any = None
        self._absent: Callable[[Any], tuple[Any, ...]] = _no_scalars
        self._nones: tuple[None, ...] = ()

    def _store_layout(self, shapes: dict[str, tuple[int, ...]]) -> None:
        """The plan and runs of :func:`~dynarm_cli.log.chunk_store.put_step` (``shapes``: the
        first step's array shapes)."""
        fields = self._fields
        self._shapes = [shapes[name] for name, is_array in fields if is_array]
        sizes = [int(np.prod(shapes[name])) if is_array else 1 for name, is_array in fields]
        old_start = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        order = [k for k, (_, a) in enumerate(fields) if a] + [
            k for k, (_, a) in enumerate(fields) if not a
        ]
        new_start = np.zeros(len(fields), dtype=np.int64)
        at = 0
        for k in order:
            new_start[k] = at
            at += sizes[k]
        n_values = 8 * at
        value_of = np.zeros(at, dtype=np.int64)  # old value index -> new value index
        for k, size in enumerate(sizes):
            value_of[old_start[k] : old_start[k] + size] = new_start[k] + np.arange(size)
        src = self._src.astype(np.int64)
        is_value = src < n_values
        src[is_value] = 8 * value_of[src[is_value] // 8] + src[is_value] % 8
        records, slots, _ = self._order
        rows_of_static = [j for j in range(len(records)) if j not in set(slots)]
        starts = np.asarray(self._static_offsets, dtype=np.int64)
        static = np.searchsorted(starts, self._dst, side="right") - 1
        row = np.asarray(rows_of_static, dtype=np.int64)[static]
        offset = self._dst - starts[static]
        by = np.lexsort((offset, row))
        row, offset, src = row[by], offset[by], src[by]
        new_run = np.ones(row.size, dtype=bool)
        new_run[1:] = (
            (row[1:] != row[:-1]) | (offset[1:] != offset[:-1] + 1) | (src[1:] != src[:-1] + 1)
        )
        heads = np.flatnonzero(new_run)
        lengths = np.diff(np.append(heads, row.size))
        self._runs = np.stack([row[heads], offset[heads], src[heads], lengths], axis=1)
        ends = np.append(starts, self._template.size)
        plan = np.zeros((len(records), 4), dtype=np.int64)
        for s_index, j in enumerate(rows_of_static):
            plan[j] = (0, ends[s_index], ends[s_index + 1], records[j][0])
        for j in slots:
            plan[j] = (1, 0, 0, records[j][0])
        self._plan = plan
        self._dynamic_rows = np.asarray(slots, dtype=np.intp)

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
        out = cls(
            fields, template, np.concatenate(dst), np.concatenate(src), static_ids,
            static_offsets, dynamic, keys, memo, source_size,
        )  # fmt: skip
        out._store_layout({name: getattr(rec, name).shape for name, a in fields if a})
        absent = [f.name for f in dataclasses.fields(rec) if getattr(rec, f.name) is None]
        out._absent, out._nones = _getter(absent), (None,) * len(absent)
        return out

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

    def check_sizes(self, rec: Any) -> None:
        """Raise ``ValueError`` when ``rec``'s float fields hold another number of values than
        the first step's (their messages would not be the channels' any more)."""
        count = sum(np.size(getattr(rec, name)) for name, _ in self._fields)
        expected = self._source_size - _STAMP.size - _STEP_FIELDS.size
        if 8 * count != expected:
            sizes = {name: np.size(getattr(rec, name)) for name, _ in self._fields}
            raise ValueError(
                f"StepRecord at t={rec.t}: its float fields hold {count} values, "
                f"the log started with {expected // 8} (sizes now: {sizes})"
            )

    @property
    def dynamic_channels(self) -> list[int]:
        """Channel ids encoded by their own encoders every step."""
        return [channel_id for _, channel_id, _ in self._dynamic]

    # -- per step ------------------------------------------------------------------------------

    def put(self, store: ChunkStore, rec: Any, t_ns: int, seq: int) -> bool:
        """Write the step's messages into ``store``'s open chunk, as ``Writer.add_message`` would
        one after another, and count it (one compiled call: the step is in the store whole or
        not at all); ``False`` (nothing written) when a float field is not the float64 array of
        the first step's shape (the caller takes its ordinary path). A chunk that now ends past
        the chunk size is finished (:meth:`ChunkStore.finish_full_chunks`, a critical section)."""
        arrays = self._arrays(rec)
        sec, nsec = divmod(t_ns, 1_000_000_000)
        try:
            if (
                list(map(_SHAPE, arrays)) != self._shapes
                or list(map(_DTYPE, arrays)) != self._dtypes
            ):
                return False
            # the values, then the float fields, the stamp and the header tail in one pack
            source = b"".join(
                [*arrays, self._tail.pack(*self._scalars(rec), sec, nsec, seq, t_ns, t_ns)]
            )
        except (AttributeError, TypeError, BufferError, struct.error):
            return False  # not an array (a list of floats), not contiguous, not a number
        if self._absent(rec) != self._nones:  # an optional field set that the log has not
            return False
        found = None
        if self._memo_all:
            with contextlib.suppress(TypeError):  # an unhashable field value: no memo this step
                found = self._memo_records.get(self._keys_of(rec))
        if found is None or found[1] is not self._plan_ends:
            found = self._dynamic_records(rec, _STAMP.pack(sec, nsec))
        dynamic, _, size = found
        store.take_pending()
        values = np.frombuffer(source, dtype=np.uint8)
        args = (self._template, self._plan, self._runs, values, dynamic)
        done = put_step(store.buf, store.state, *args, store.table, t_ns)
        if done < 0:  # no room: grow, then again
            store.reserve(size, self._plan.shape[0])
            done = put_step(store.buf, store.state, *args, store.table, t_ns)
        if done > 0:
            store.finish_full_chunks()
        return True

    def _dynamic_records(self, rec: Any, stamp: bytes) -> tuple[NDArray[np.uint8], Any, int]:
        """The dynamic messages' records of the step (their step fields 0) one after another,
        their bounds and the step's size [bytes]; ``self._plan``'s dynamic rows are set to
        them."""
        if not self._dynamic:
            return _NO_BYTES, self._plan_ends, self._template.size
        key: tuple[Any, ...] | None = self._keys_of(rec)
        try:
            hash(key)
        except TypeError:  # an unhashable field value (a list): no memo this step
            key = None
        if key is not None and self._memo_all:
            found = self._memo_records.get(key)
            if found is None:
                if len(self._memo_records) >= MEMO_SIZE:
                    self._memo_records.clear()
                found = self._memo_records[key] = self._encode_dynamic(rec, stamp, key)
        else:
            found = self._encode_dynamic(rec, stamp, key)
        ends = found[1]
        if ends is not self._plan_ends:
            self._plan[self._dynamic_rows, 1] = ends[:-1]
            self._plan[self._dynamic_rows, 2] = ends[1:]
            self._plan_ends = ends
        return found

    def _encode_dynamic(
        self, rec: Any, stamp: bytes, key: tuple[Any, ...] | None
    ) -> tuple[NDArray[np.uint8], NDArray[np.int64], int]:
        """(the dynamic records, their bounds, the step's size [bytes]) of ``rec`` (memoised per
        channel where it may)."""
        records: list[bytes] = []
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
            records.append(_HEADER.pack(OP_MESSAGE, 22 + len(data), channel_id, 0, 0, 0) + data)
        ends = np.concatenate([[0], np.cumsum([len(r) for r in records])]).astype(np.int64)
        size = self._template.size + int(ends[-1])
        return np.frombuffer(b"".join(records), dtype=np.uint8), ends, size
