"""Fast CDR (ROS 2, little endian) encoders for the few message types a dynarm log uses.

The generic encoder of ``mcap_ros2`` walks the message definition field by field in Python for
every message (~60 µs per message), too slow for 16 channels at 1 kHz. Here each channel gets a
precompiled byte template: the layout of a message only depends on its constant parts (frame id,
name list, array lengths), so the constant bytes are built once and each message only packs the
time stamp and the float64 payloads between them. The output is byte-identical to
``mcap_ros2``'s encoder (checked in ``tests/test_log.py``).
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence

import numpy as np

#: CDR encapsulation header: little-endian plain CDR (``CDR_LE``), options 0.
CDR_LE_HEADER = b"\x00\x01\x00\x00"

_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")
_F64 = struct.Struct("<d")

#: ``DiagnosticStatus.level`` values.
LEVEL_OK = 0
LEVEL_WARN = 1
LEVEL_ERROR = 2


def _cdr_string(value: str) -> bytes:
    """Bytes of a CDR string without its length prefix (UTF-8 + NUL)."""
    return value.encode("utf-8") + b"\0"


class _Layout:
    """Builds a CDR stream as constant byte runs separated by fixed-size variable slots.

    Offsets are relative to the end of the 4-byte encapsulation header, as CDR alignment is.
    """

    def __init__(self) -> None:
        self._consts: list[bytes] = []
        self._buf = bytearray(CDR_LE_HEADER)
        self._off = 0
        #: Byte offset of every slot from the start of the message (header included).
        self.slot_offsets: list[int] = []

    @property
    def size(self) -> int:
        """Message length in bytes so far (header included)."""
        return len(CDR_LE_HEADER) + self._off

    def align(self, size: int) -> None:
        """Pad with zeros to a multiple of ``size`` bytes."""
        pad = -self._off % size
        self._buf += bytes(pad)
        self._off += pad

    def u32(self, value: int) -> None:
        """Append a constant uint32."""
        self.align(4)
        self._buf += _U32.pack(value)
        self._off += 4

    def string(self, value: str) -> None:
        """Append a constant string (length prefix + UTF-8 + NUL)."""
        data = _cdr_string(value)
        self.u32(len(data))
        self._buf += data
        self._off += len(data)

    def slot(self, size: int, align: int) -> None:
        """Reserve a variable run of ``size`` bytes aligned to ``align``."""
        self.align(align)
        self.slot_offsets.append(len(CDR_LE_HEADER) + self._off)
        self._consts.append(bytes(self._buf))
        self._buf = bytearray()
        self._off += size

    def float64_sequence(self, length: int) -> None:
        """Append a float64 sequence of constant ``length``; its values are a slot."""
        self.u32(length)
        if length:
            self.slot(8 * length, 8)

    def build(self) -> Callable[[Sequence[bytes]], bytes]:
        """Return ``encode(slot_values) -> message bytes`` for the slots reserved so far."""
        consts = [*self._consts, bytes(self._buf)]
        n_slots = len(consts) - 1
        template: list[bytes] = [b""] * (2 * n_slots + 1)
        template[0::2] = consts

        def encode(values: Sequence[bytes]) -> bytes:
            parts = template.copy()
            parts[1::2] = values
            return b"".join(parts)

        return encode


def stamp_bytes(t_ns: int) -> bytes:
    """``builtin_interfaces/Time`` bytes (int32 sec, uint32 nanosec) of ``t_ns`` [ns]."""
    sec, nsec = divmod(t_ns, 1_000_000_000)
    return _STAMP.pack(sec, nsec)


def f64_bytes(values: np.ndarray) -> bytes:
    """Little-endian float64 bytes of a vector."""
    return np.ascontiguousarray(values, dtype="<f8").tobytes()


def _joint_state_layout(
    names: Sequence[str], lengths: tuple[int, int, int], frame_id: str
) -> _Layout:
    layout = _Layout()
    layout.slot(8, 4)  # header.stamp
    layout.string(frame_id)
    layout.u32(len(names))
    for name in names:
        layout.string(name)
    for length in lengths:
        layout.float64_sequence(length)
    return layout


def _xyz_stamped_layout(frame_id: str) -> _Layout:
    layout = _Layout()
    layout.slot(8, 4)  # header.stamp
    layout.string(frame_id)
    layout.slot(24, 8)  # point / vector
    return layout


def joint_state_encoder(
    names: Sequence[str], lengths: tuple[int, int, int], frame_id: str = ""
) -> Callable[[bytes, Sequence[bytes]], bytes]:
    """Encoder of ``sensor_msgs/msg/JointState`` with a constant name list.

    Args:
        names: ``name`` array.
        lengths: lengths of ``position``, ``velocity`` and ``effort`` (each 0 or ``len(names)``).
        frame_id: ``header.frame_id``.

    Returns:
        ``encode(stamp, arrays)``: ``stamp`` from :func:`stamp_bytes`, ``arrays`` the float64
        bytes (:func:`f64_bytes`) of the non-empty fields in position, velocity, effort order.
    """
    body = _joint_state_layout(names, lengths, frame_id).build()

    def encode(stamp: bytes, arrays: Sequence[bytes]) -> bytes:
        return body((stamp, *arrays))

    return encode


def joint_state_offsets(
    names: Sequence[str], lengths: tuple[int, int, int], frame_id: str = ""
) -> tuple[int, list[int]]:
    """(message length, slot offsets [stamp, non-empty arrays...]) of that JointState layout."""
    layout = _joint_state_layout(names, lengths, frame_id)
    return layout.size, layout.slot_offsets


def xyz_stamped_offsets(frame_id: str) -> tuple[int, list[int]]:
    """(message length, slot offsets [stamp, xyz]) of a PointStamped / Vector3Stamped."""
    layout = _xyz_stamped_layout(frame_id)
    return layout.size, layout.slot_offsets


def xyz_stamped_encoder(frame_id: str) -> Callable[[bytes, bytes], bytes]:
    """Encoder of ``geometry_msgs/msg/PointStamped`` or ``Vector3Stamped`` (same layout).

    Returns:
        ``encode(stamp, xyz)``: ``xyz`` the 24 float64 bytes of x, y, z.
    """
    body = _xyz_stamped_layout(frame_id).build()

    def encode(stamp: bytes, xyz: bytes) -> bytes:
        return body((stamp, xyz))

    return encode


def encode_float64(value: float) -> bytes:
    """``std_msgs/msg/Float64`` message bytes."""
    return CDR_LE_HEADER + _F64.pack(value)


class _Stream:
    """Minimal dynamic CDR writer (strings and small integers only)."""

    __slots__ = ("buf", "off")

    def __init__(self) -> None:
        self.buf = bytearray(CDR_LE_HEADER)
        self.off = 0

    def u8(self, value: int) -> None:
        self.buf.append(value)
        self.off += 1

    def u32(self, value: int) -> None:
        pad = -self.off % 4
        if pad:
            self.buf += bytes(pad)
        self.buf += _U32.pack(value)
        self.off += pad + 4

    def string(self, value: str) -> None:
        data = _cdr_string(value)
        self.u32(len(data))
        self.buf += data
        self.off += len(data)


def encode_diagnostic_status(
    level: int,
    name: str,
    message: str,
    hardware_id: str,
    values: Sequence[tuple[str, str]],
) -> bytes:
    """``diagnostic_msgs/msg/DiagnosticStatus`` message bytes.

    Args:
        level: 0 OK, 1 WARN, 2 ERROR, 3 STALE.
        name, message, hardware_id: the string fields.
        values: ``(key, value)`` pairs of the ``KeyValue`` array.
    """
    out = _Stream()
    out.u8(level)
    out.string(name)
    out.string(message)
    out.string(hardware_id)
    out.u32(len(values))
    for key, value in values:
        out.string(key)
        out.string(value)
    return bytes(out.buf)
