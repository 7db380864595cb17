"""Write a dynarm log: one MCAP file, ROS 2 (CDR) messages on the topics of :data:`CHANNELS`.

The file uses the ``ros2`` MCAP profile with ``ros2msg`` schemas taken from rosbags' ROS 2 Humble
typestore and CDR message encoding, which is what ``mcap_ros2.writer.Writer`` produces, so
Foxglove, PlotJuggler, rosbags and ``mcap_ros2`` open it. The records are written with
``mcap.writer.Writer`` directly (the same writer ``mcap_ros2`` wraps) because the per-message
encoder of ``mcap_ros2`` is too slow for 1 kHz logs; the messages are encoded by the precompiled
templates of :mod:`dynarm_cli.log.cdr`, byte-identical to ``mcap_ros2``'s encoder.

The output is atomic: everything goes to a temporary file in the target directory that is renamed
to the target on :meth:`McapLogWriter.close`. Each step, the set-up and the close are critical
sections (:func:`~dynarm_cli.interrupts.deferred_signals`): an interrupt lands between two steps,
never inside one, so a partial log (:func:`partial_log_path`) always reads back.
"""

from __future__ import annotations

import contextlib
import json
import math
import operator
from collections.abc import Callable, Iterable
from pathlib import Path
from types import TracebackType
from typing import IO

import numpy as np

from dynarm_cli.interrupts import Interrupted, add_note, deferred_signals
from dynarm_cli.log import cdr
from dynarm_cli.log.atomic import (
    check_replaceable,
    commit,
    create_temp,
    discard,
    is_write_error,
    write_error,
)
from dynarm_cli.log.channels import (
    CHANNELS,
    DEFAULT_TF_RATE_HZ,
    DIAGNOSTIC_STATUS,
    ERROR_STATUSES,
    FLAGGED_KEY,
    FLOAT64,
    FORMAT_VERSION,
    ID_STATUS_NAME,
    JOINT_STATE,
    MESSAGE_TYPES,
    METADATA_NAME,
    POINT_STAMPED,
    SCENARIO_ATTACHMENT,
    SCENARIO_MEDIA_TYPE,
    SCENARIO_SHA256_KEY,
    VECTOR3_STAMPED,
    Channel,
)
from dynarm_cli.log.chunk_store import COMPRESSIONS, ZSTD_LEVELS, ChunkStore, open_writer
from dynarm_cli.log.integrity import scenario_sha256
from dynarm_cli.log.mcap_fast import ChunkAppender
from dynarm_cli.log.msgdefs import ros2_msgdef
from dynarm_cli.log.records import (
    JOINT_LIMIT_FIELDS,
    OPTIONAL_FIELDS,
    ROTOR_LIMIT_FIELDS,
    VECTOR_FIELDS,
    LogMeta,
    StepRecord,
)
from dynarm_cli.log.scene import RobotScene
from dynarm_cli.log.scene_writer import SceneWriter

_LIBRARY = "dynarm-log"
_JOINT_STATE_ARRAYS = ("position", "velocity", "effort")

#: ``(stamp bytes, record) -> message bytes`` for one channel.
_Emit = Callable[[bytes, StepRecord], bytes]
#: A record's vector fields (:data:`VECTOR_FIELDS` order) as a tuple, in one call.
_VECTOR_VALUES = operator.attrgetter(*VECTOR_FIELDS)


def _json_floats(values: np.ndarray) -> str:
    """JSON list of floats; non-finite values as the strings ``"inf"``, ``"-inf"``, ``"nan"``."""
    out: list[float | str] = []
    for v in values.tolist():
        out.append(v if math.isfinite(v) else repr(v))
    return json.dumps(out)


def meta_to_metadata(
    meta: LogMeta,
    *,
    complete: bool,
    error: str,
    steps: int,
    optional: tuple[str, ...],
    tf_rate_hz: float | None = None,
) -> dict[str, str]:
    """The ``dynarm`` MCAP metadata record (every value a string; lists/dicts as JSON).

    Args:
        meta: run description.
        complete: ``False`` when the run stopped early and the log holds what was written.
        error: error text of an incomplete log.
        steps: number of control steps written.
        optional: optional StepRecord fields the log carries.
        tf_rate_hz: rate of ``/tf`` [Hz] when the log draws the robot (key ``tf_rate_hz``).
    """
    data: dict[str, str] = {
        "format_version": str(FORMAT_VERSION),
        "complete": "true" if complete else "false",
        "error": error,
        "steps": str(steps),
        "optional_fields": json.dumps(list(optional)),
        "kind": meta.kind,
        "robot_name": meta.robot_name,
        "joint_names": json.dumps(list(meta.joint_names)),
        "skeleton_joints": json.dumps(list(meta.skeleton_joints)),
        "vectoring_joints": json.dumps(list(meta.vectoring_joints)),
        "rotor_names": json.dumps(list(meta.rotor_names)),
        "rate_hz": repr(meta.rate_hz),
        "scenario_name": meta.scenario_name,
        "scenario_hash": meta.scenario_hash,
        SCENARIO_SHA256_KEY: scenario_sha256(meta.scenario_yaml),
        "versions": json.dumps(meta.versions, sort_keys=True),
        "settings": json.dumps(meta.settings, sort_keys=True),
        "sim_realism": json.dumps(meta.sim_realism, sort_keys=True, allow_nan=False),
    }
    if tf_rate_hz is not None:
        data["tf_rate_hz"] = repr(float(tf_rate_hz))
    for name in (*JOINT_LIMIT_FIELDS, *ROTOR_LIMIT_FIELDS):
        data[name] = _json_floats(getattr(meta, name))
    return data


def check_compression(compression: str, level: int | None) -> None:
    """Raise ``ValueError`` for an unknown chunk compression, or a level it does not take."""
    if compression not in COMPRESSIONS:
        raise ValueError(f"compression {compression!r}: must be one of {', '.join(COMPRESSIONS)}")
    if level is None:
        return
    if compression != "zstd":
        raise ValueError(f"compression level {level}: only zstd takes a level, not {compression}")
    if type(level) is not int or level not in ZSTD_LEVELS:
        raise ValueError(
            f"compression level {level!r}: zstd takes an integer "
            f"{ZSTD_LEVELS.start}..{ZSTD_LEVELS.stop - 1}"
        )


def status_level(status: str, flagged: bool) -> int:
    """``DiagnosticStatus.level`` of a step: 2 error status, 1 flagged, 0 otherwise."""
    if status in ERROR_STATUSES:
        return cdr.LEVEL_ERROR
    return cdr.LEVEL_WARN if flagged else cdr.LEVEL_OK


def split_limit(label: str) -> tuple[str, str]:
    """``"thrust.thrust2:max"`` → ``("thrust.thrust2", "max")``; lossless (:func:`join_limit`)."""
    head, sep, tail = label.rpartition(":")
    if sep and head and tail:
        return head, tail
    return label, ""


def join_limit(key: str, value: str) -> str:
    """Inverse of :func:`split_limit`."""
    return f"{key}:{value}" if value else key


#: The infix of a partial log's name: ``sim.mcap`` → ``sim.partial.mcap``.
PARTIAL_INFIX = ".partial"


def partial_log_path(path: Path) -> Path:
    """Where a run that does not finish keeps its log: ``DIR/sim.mcap`` → ``DIR/sim.partial.mcap``."""
    path = Path(path)
    return path.with_name(f"{path.stem}{PARTIAL_INFIX}{path.suffix}")


class McapLogWriter:
    """Context manager writing one dynarm log (MCAP, ROS 2 messages).

    Usage::

        with McapLogWriter(path, meta) as log:
            for rec in steps:
                log.write_step(rec)

    The file appears at ``path`` only when the log is closed (temporary file + rename). On an
    exception inside the ``with`` block (an :class:`~dynarm_cli.interrupts.Interrupted` included)
    the temporary file is removed, unless ``keep_partial`` is set and at least one step was
    written: then the steps written so far are finalised into a valid log at
    :func:`partial_log_path` (``sim.partial.mcap``) whose ``dynarm`` metadata says
    ``complete: false`` with the error text (e.g. a diverged simulation), and the exception gets
    the note ``partial log kept: PATH (N steps)``. Every step is written whole or not at all.
    A failure inside the MCAP library itself (e.g. a full disk) leaves nothing: the file's state
    is then unknown.

    Args:
        path: log file to create (``.mcap`` suffix recommended; rosbags needs it).
        meta: run description; fixes the joint and rotor order of every step.
        keep_partial: on an exception, keep the steps written so far as a closed partial log.
        compression: MCAP chunk compression, ``"zstd"`` (default), ``"lz4"`` or ``"none"``.
        compression_level: zstd's level (:data:`~dynarm_cli.log.chunk_store.ZSTD_LEVELS`;
            ``None``: 3, the ``mcap`` library's); only with ``"zstd"``.
        chunk_size: MCAP chunk size [bytes].
        scene: the robot's URDF and frame tree: when given, the log also carries
            ``/robot_description``, ``/tf_static``, ``/tf``, ``/dynarm/thrust_markers`` and
            ``/dynarm/link_markers`` (:data:`~dynarm_cli.log.channels.SCENE_CHANNELS`).
        tf_rate_hz: rate of ``/tf`` and the thrust markers [Hz]: a step is drawn when at least
            ``1 / tf_rate_hz`` has passed since the last drawn one (the first step always);
            ``0`` writes the static channels only.

    Raises:
        ValueError: unknown compression or level, or a negative or non-finite ``tf_rate_hz``.
    """

    def __init__(
        self,
        path: Path,
        meta: LogMeta,
        *,
        keep_partial: bool = False,
        compression: str = "zstd",
        compression_level: int | None = None,
        chunk_size: int = 1024 * 1024,
        scene: RobotScene | None = None,
        tf_rate_hz: float = DEFAULT_TF_RATE_HZ,
    ) -> None:
        check_compression(compression, compression_level)
        if not (math.isfinite(tf_rate_hz) and tf_rate_hz >= 0.0):
            raise ValueError(f"tf_rate_hz must be a finite number >= 0 [Hz], got {tf_rate_hz!r}")
        self.scene = scene
        self.tf_rate_hz = float(tf_rate_hz)
        self._scene: SceneWriter | None = None
        self.path = Path(path)
        self.meta = meta
        self.keep_partial = keep_partial
        #: the file this writer left: ``path``, the partial log, or ``None`` (not closed, or
        #: nothing kept)
        self.kept: Path | None = None
        self._broken = False
        self._steps = 0
        self._last_ns = -1
        self._closed = False
        self._optional: tuple[str, ...] | None = None
        self._expected_shapes: list[tuple[int, ...] | None] | None = None  # of _check
        self._sizes = {"joints": meta.nq, "rotors": meta.nr, "xyz": 3}
        self._emitters: list[tuple[int, _Emit]] = []
        self._file: IO[bytes] | None = None
        self._appender: ChunkAppender | ChunkStore | None = None
        check_replaceable(self.path)
        self._tmp = create_temp(self.path)
        try:
            self._start(chunk_size, compression, compression_level)
        except BaseException as exc:
            self._discard(exc)
            raise

    # -- setup ---------------------------------------------------------------------------------

    def _start(self, chunk_size: int, compression: str, level: int | None) -> None:
        """Open the temporary file and write the header, schemas, attachment and channels."""
        meta = self.meta
        msgdefs = {t: ros2_msgdef(t).encode("utf-8") for t in MESSAGE_TYPES}  # may load rosbags
        if self.scene is not None:
            SceneWriter.prepare(self.scene)
        with deferred_signals():
            self._file = open(self._tmp, "wb")  # noqa: SIM115 - closed in _finalise/_discard
            self._writer = open_writer(
                self._file,
                compression=compression,
                level=level,
                chunk_size=chunk_size,
                enable_crcs=True,
                # CRC of the whole data section (header, chunks, metadata, attachments), checked
                # by every read (log/integrity.py)
                enable_data_crcs=True,
            )
            self._writer.start(profile="ros2", library=_LIBRARY)
            # add_message's work for a whole step in one call (the same bytes; log/mcap_fast.py)
            self._appender = (
                ChunkAppender(self._writer) if ChunkAppender.supports(self._writer) else None
            )
            self._schemas = {
                # schema name = ROS 2 type ``pkg/msg/Name``, as ``ros2 bag`` writes it
                t: self._writer.register_schema(t, "ros2msg", msgdefs[t])
                for t in MESSAGE_TYPES
            }
            self._writer.add_attachment(
                create_time=0,
                log_time=0,
                name=SCENARIO_ATTACHMENT,
                media_type=SCENARIO_MEDIA_TYPE,
                data=meta.scenario_yaml.encode("utf-8"),
            )
            for channel in CHANNELS:
                if not channel.optional:
                    self._add_channel(channel, frozenset())
            if self.scene is not None:
                self._scene = SceneWriter(self._writer, self.scene, self.tf_rate_hz)

    def _add_channel(self, channel: Channel, present: frozenset[str]) -> None:
        """Register ``channel`` and its precompiled encoder."""
        channel_id = self._writer.register_channel(
            topic=channel.topic,
            message_encoding="cdr",
            schema_id=self._schemas[channel.msgtype],
        )
        self._emitters.append((channel_id, self._make_emit(channel, present)))

    def _make_emit(self, channel: Channel, present: frozenset[str]) -> _Emit:
        """Encoder ``(stamp, record) -> bytes`` of ``channel``.

        ``present``: optional StepRecord fields the log carries (others written as empty arrays).
        """
        if channel.msgtype == JOINT_STATE:
            names = self.meta.joint_names if channel.names == "joints" else self.meta.rotor_names
            by_pos = dict(channel.fields)
            carried = [
                by_pos[p]
                if p in by_pos and (by_pos[p] not in OPTIONAL_FIELDS or by_pos[p] in present)
                else None
                for p in _JOINT_STATE_ARRAYS
            ]
            lengths = (
                len(names) if carried[0] else 0,
                len(names) if carried[1] else 0,
                len(names) if carried[2] else 0,
            )
            encode_js = cdr.joint_state_encoder(names, lengths, channel.frame_id)
            attrs = [a for a in carried if a is not None]
            f64 = cdr.f64_bytes

            def emit_js(stamp: bytes, rec: StepRecord) -> bytes:
                return encode_js(stamp, [f64(getattr(rec, a)) for a in attrs])

            return emit_js
        if channel.msgtype in (POINT_STAMPED, VECTOR3_STAMPED):
            encode_xyz = cdr.xyz_stamped_encoder(channel.frame_id)
            attr = channel.fields[0][1]
            f64 = cdr.f64_bytes

            def emit_xyz(stamp: bytes, rec: StepRecord) -> bytes:
                return encode_xyz(stamp, f64(getattr(rec, attr)))

            return emit_xyz
        if channel.msgtype == FLOAT64:
            attr = channel.fields[0][1]

            def emit_f64(stamp: bytes, rec: StepRecord) -> bytes:
                return cdr.encode_float64(float(getattr(rec, attr)))

            return emit_f64
        if channel.msgtype == DIAGNOSTIC_STATUS:
            hardware_id = self.meta.robot_name

            def emit_status(stamp: bytes, rec: StepRecord) -> bytes:
                values = [(FLAGGED_KEY, "true" if rec.flagged else "false")]
                values.extend(split_limit(label) for label in rec.active_limits)
                return cdr.encode_diagnostic_status(
                    status_level(rec.status, bool(rec.flagged)),
                    ID_STATUS_NAME,
                    rec.status,
                    hardware_id,
                    values,
                )

            return emit_status
        raise ValueError(f"no encoder for message type {channel.msgtype}")  # pragma: no cover

    def _start_optional(self, rec: StepRecord) -> None:
        """Fix the optional channels from the first step and register them."""
        present = frozenset(f for f in OPTIONAL_FIELDS if getattr(rec, f) is not None)
        self._optional = tuple(f for f in OPTIONAL_FIELDS if f in present)
        for channel in CHANNELS:
            if channel.optional and present.intersection(channel.record_fields):
                self._add_channel(channel, present)

    # -- writing -------------------------------------------------------------------------------

    @property
    def steps(self) -> int:
        """Number of steps written so far."""
        return self._steps

    @property
    def last_time(self) -> float | None:
        """Time [s] of the last step written, ``None`` before the first."""
        return None if self._last_ns < 0 else self._last_ns / 1e9

    def _check(self, rec: StepRecord) -> None:
        """Validate a record against the meta; normalise nothing (the record is not modified).

        The vector fields' shapes are fetched in one ``attrgetter`` call and compared with the
        expected ones as one list (~2 µs); only a record that differs takes the field-by-field
        check below, which names the field.

        Raises:
            ValueError: wrong vector size, non-finite or decreasing time, or a change in which
                optional fields are set.
        """
        assert self._optional is not None
        if self._expected_shapes is None:
            self._expected_shapes = [
                None
                if name in OPTIONAL_FIELDS and name not in self._optional
                else (self._sizes[size_class],)
                for name, size_class in VECTOR_FIELDS.items()
            ]
        shapes = [
            v.shape if type(v) is np.ndarray else (None if v is None else np.shape(v))
            for v in _VECTOR_VALUES(rec)
        ]
        if shapes == self._expected_shapes:
            return
        self._check_fields(rec)

    def _check_fields(self, rec: StepRecord) -> None:
        """:meth:`_check` field by field (raises naming the first field that differs)."""
        for name, size_class in VECTOR_FIELDS.items():
            value = getattr(rec, name)
            if value is None:
                if name in OPTIONAL_FIELDS:
                    continue
                raise ValueError(f"StepRecord.{name} is None")
            shape = value.shape if type(value) is np.ndarray else np.shape(value)
            if shape != (self._sizes[size_class],):
                raise ValueError(
                    f"StepRecord.{name} at t={rec.t} has shape {shape}, "
                    f"expected ({self._sizes[size_class]},)"
                )
        assert self._optional is not None
        present = tuple(f for f in OPTIONAL_FIELDS if getattr(rec, f) is not None)
        if present != self._optional:
            raise ValueError(
                f"StepRecord at t={rec.t} sets optional fields {present}, the log started "
                f"with {self._optional}"
            )

    def write_step(self, rec: StepRecord) -> None:
        """Append one control step (one message on every channel, stamped ``rec.t``).

        Time is stored in nanoseconds (header stamp and MCAP log time), so ``t`` is kept to
        1 ns; ``t = k / rate_hz`` round-trips exactly.

        Raises:
            ValueError: the writer is closed, ``t`` is not after the previous step's, or the
                record does not match the meta.
        """
        if self._closed:
            raise ValueError(f"log {self.path} is closed")
        t = float(rec.t)
        if not math.isfinite(t) or t < 0.0:
            raise ValueError(f"StepRecord.t must be finite and >= 0, got {rec.t!r}")
        t_ns = round(t * 1e9)
        if t_ns <= self._last_ns:
            raise ValueError(
                f"StepRecord.t={t} does not advance past the previous step "
                f"({self._last_ns / 1e9} s); steps need increasing times (1 ns resolution)"
            )
        with deferred_signals():  # the channels registered on the first step, and the step
            if self._optional is None:
                self._start_optional(rec)
            self._check(rec)
            stamp = cdr.stamp_bytes(t_ns)
            # Encode every message before writing any, so a failure never leaves half a step.
            encoded = [(channel_id, emit(stamp, rec)) for channel_id, emit in self._emitters]
            if self._scene is not None:
                self._scene.encode_step(t_ns, rec, encoded)
            seq = self._steps
            try:
                if self._appender is not None:
                    self._appender.add_messages(encoded, t_ns, seq)
                else:
                    for channel_id, data in encoded:
                        self._writer.add_message(channel_id, t_ns, data, t_ns, seq)
            except BaseException:
                self._broken = True  # the MCAP writer's state is unknown: keep nothing
                raise
            self._steps += 1
            self._last_ns = t_ns

    # -- closing -------------------------------------------------------------------------------

    def _finalise(self, *, complete: bool, error: str, target: Path) -> None:
        """Write the metadata, finish the MCAP file and rename it to ``target``."""
        self._closed = True
        try:
            with deferred_signals():
                self._writer.add_metadata(
                    METADATA_NAME,
                    meta_to_metadata(
                        self.meta,
                        complete=complete,
                        error=error,
                        steps=self._steps,
                        optional=self._optional or (),
                        tf_rate_hz=self.tf_rate_hz if self._scene is not None else None,
                    ),
                )
                self._writer.finish()
                assert self._file is not None
                self._file.close()
                commit(self._tmp, target, partial=not complete)
                self.kept = target
        except BaseException as exc:
            if self.kept is None:  # an interrupt held until the rename is not a failure
                self._discard(exc)
            raise

    def _discard(self, exc: BaseException) -> None:
        """Close and remove the temporary file."""
        self._closed = True
        with deferred_signals():
            if self._file is not None:
                with contextlib.suppress(OSError):  # a full disk fails the flush of close() too
                    self._file.close()
            discard(self._tmp)
        if is_write_error(exc, self._tmp):
            raise write_error(self.path, exc) from exc  # type: ignore[arg-type]

    @property
    def written(self) -> bool:
        """Whether this writer moved a finished (complete or partial) log into place."""
        return self.kept is not None

    def close(self) -> None:
        """Finalise a complete log and move it to :attr:`path` (idempotent)."""
        if not self._closed:
            self._finalise(complete=True, error="", target=self.path)

    def abort(self, error: BaseException) -> None:
        """End the log after a failure (what ``__exit__`` does on an exception).

        With ``keep_partial`` and at least one step written, the steps so far become a closed
        log at :func:`partial_log_path` marked ``complete: false`` with ``error``'s text, and
        ``error`` gets the note ``partial log kept: PATH (N steps)`` (an
        :class:`~dynarm_cli.interrupts.Interrupted` also its ``at_time``); otherwise the
        temporary file is removed and nothing is written. A write error (disk full, read-only
        file system) is never kept as a partial log: the temporary file is removed and
        :class:`~dynarm_cli.errors.OutputWriteError` naming :attr:`path` is raised from it.
        """
        if self._closed:
            return
        if not (
            self.keep_partial
            and self._steps > 0
            and not self._broken
            and not is_write_error(error, self._tmp)
        ):
            self._discard(error)
            return
        target = partial_log_path(self.path)
        try:
            self._finalise(complete=False, error=f"{type(error).__name__}: {error}", target=target)
        finally:
            if self.kept is not None:
                add_note(error, f"partial log kept: {target} ({self._steps} steps)")
                if isinstance(error, Interrupted) and error.at_time is None:
                    error.at_time = self.last_time

    def __enter__(self) -> McapLogWriter:
        """Return the writer."""
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        """Close on success, :meth:`abort` on an exception (which propagates)."""
        if exc is None:
            self.close()
        else:
            self.abort(exc)


def write_log(
    path: Path, meta: LogMeta, records: Iterable[StepRecord], *, keep_partial: bool = False
) -> None:
    """Write an iterable of :class:`StepRecord` to ``path`` in one go."""
    with McapLogWriter(path, meta, keep_partial=keep_partial) as log:
        for rec in records:
            log.write_step(rec)
