"""CDR encoders of the robot-drawing channels: ``String``, ``TFMessage`` and ``MarkerArray``.

As in :mod:`dynarm_cli.log.cdr`, each message of constant layout (frame names, array lengths)
is a byte template built once; a message then only writes its variable bytes (stamps, floats)
into a preallocated buffer in one fancy-indexed numpy assignment. The output is byte-identical
to ``mcap_ros2``'s generic encoder (``tests/test_log_scene_cdr.py``).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

import numpy as np

from dynarm_cli.log.cdr import CDR_LE_HEADER
from dynarm_cli.quaternion import quat_rotate

_NS = 1_000_000_000

#: ``visualization_msgs/msg/Marker`` types and actions used here.
MARKER_ARROW = 0
MARKER_LINE_LIST = 5
MARKER_ADD = 0


class _Builder:
    """A CDR byte stream with the offsets of its variable runs (alignment after the header)."""

    def __init__(self) -> None:
        self.buf = bytearray(CDR_LE_HEADER)

    @property
    def pos(self) -> int:
        """Offset from the start of the message (header included)."""
        return len(self.buf)

    def align(self, size: int) -> None:
        self.buf += bytes(-(len(self.buf) - len(CDR_LE_HEADER)) % size)

    def pack(self, fmt: str, *values: float | int, align: int) -> None:
        self.align(align)
        self.buf += struct.pack("<" + fmt, *values)

    def string(self, value: str) -> None:
        data = value.encode("utf-8") + b"\0"
        self.pack("I", len(data), align=4)
        self.buf += data

    def hole(self, size: int, align: int) -> int:
        """Reserve ``size`` zero bytes aligned to ``align``; return their offset."""
        self.align(align)
        at = self.pos
        self.buf += bytes(size)
        return at


def encode_string(text: str) -> bytes:
    """``std_msgs/msg/String`` message bytes."""
    out = _Builder()
    out.string(text)
    return bytes(out.buf)


def _stamp_rows(t_ns: int, n: int, dtype: np.dtype) -> np.ndarray:
    rows = np.empty(n, dtype=dtype)
    sec, nsec = divmod(int(t_ns), _NS)
    rows["sec"] = sec
    rows["nsec"] = nsec
    return rows


class _Template:
    """A message template and the byte positions its per-message rows are written to."""

    def __init__(self, out: _Builder, runs: list[tuple[int, int]], row: np.dtype) -> None:
        self._msg = np.frombuffer(bytes(out.buf), dtype=np.uint8).copy()
        self._idx = np.concatenate(
            [np.arange(at, at + size) for at, size in runs] or [np.empty(0, dtype=np.intp)]
        )
        self._row = row
        if self._idx.size % row.itemsize:  # pragma: no cover - a builder bug
            raise ValueError("variable runs do not fit the row layout")

    def fill(self, rows: np.ndarray) -> bytes:
        self._msg[self._idx] = rows.view(np.uint8)
        return self._msg.tobytes()


_TF_ROW = np.dtype([("sec", "<i4"), ("nsec", "<u4"), ("xf", "<f8", (7,))])


class TfMessageEncoder:
    """``tf2_msgs/msg/TFMessage`` of constant edges: only stamps and transforms vary.

    Args:
        edges: ``(parent frame, child frame)`` of every ``TransformStamped``, in order.
    """

    def __init__(self, edges: Sequence[tuple[str, str]]) -> None:
        out = _Builder()
        out.pack("I", len(edges), align=4)
        runs: list[tuple[int, int]] = []
        for parent, child in edges:
            stamp = out.hole(8, 4)
            out.string(parent)
            out.string(child)
            runs.extend(((stamp, 8), (out.hole(56, 8), 56)))
        self.n_edges = len(edges)
        self._template = _Template(out, runs, _TF_ROW)

    def encode(self, t_ns: int, transforms: np.ndarray) -> bytes:
        """Message at ``t_ns`` [ns] with ``transforms`` ``(E, 7)`` ``[x, y, z, qx, qy, qz, qw]``."""
        rows = _stamp_rows(t_ns, self.n_edges, _TF_ROW)
        rows["xf"] = transforms
        return self._template.fill(rows)


def _marker(
    out: _Builder,
    *,
    frame_id: str,
    ns: str,
    marker_id: int,
    marker_type: int,
    pose: Sequence[float],
    scale: Sequence[float],
    color: Sequence[float],
    points: Sequence[Sequence[float]],
) -> tuple[int, int]:
    """Append one ``Marker`` (ADD, no lifetime, frame-locked); return the offsets of its
    stamp and of its last point's z."""
    stamp = out.hole(8, 4)
    out.string(frame_id)
    out.string(ns)
    out.pack("iii", marker_id, marker_type, MARKER_ADD, align=4)
    out.pack("7d", *pose, align=8)
    out.pack("3d", *scale, align=8)
    out.pack("4f", *color, align=4)
    out.pack("iI", 0, 0, align=4)  # lifetime 0: until replaced
    out.pack("B", 1, align=1)  # frame_locked: moves with its frame
    out.pack("I", len(points), align=4)
    last_z = 0
    for p in points:
        out.pack("3d", *p, align=8)
        last_z = out.pos - 8
    out.pack("I", 0, align=4)  # colors
    out.string("")  # texture_resource
    out.pack("iI", 0, 0, align=4)  # texture.header.stamp
    out.string("")  # texture.header.frame_id
    out.string("")  # texture.format
    out.pack("I", 0, align=4)  # texture.data
    out.pack("I", 0, align=4)  # uv_coordinates
    out.string("")  # text
    out.string("")  # mesh_resource
    out.string("")  # mesh_file.filename
    out.pack("I", 0, align=4)  # mesh_file.data
    out.pack("B", 0, align=1)  # mesh_use_embedded_materials
    return stamp, last_z


#: Arrow colour (RGBA): orange.
THRUST_COLOR = (1.0, 0.55, 0.0, 1.0)
#: Arrow shaft diameter, head diameter, head length [m].
THRUST_ARROW_SIZE = (0.012, 0.03, 0.04)


class ThrustArrowsEncoder:
    """``visualization_msgs/msg/MarkerArray``: one arrow per rotor along its thrust axis.

    Marker ``i`` (namespace ``thrust``) is an ARROW in ``frames[i]`` from the rotor origin to
    ``λ_i · scale`` along the rotor's +z; only the stamps and the arrow lengths vary.

    Args:
        frames: the TF frame of each rotor.
        poses: ``(Nr, 7)`` rotor poses in those frames.
        scale: arrow length per newton [m/N].
    """

    def __init__(self, frames: Sequence[str], poses: np.ndarray, scale: float) -> None:
        out = _Builder()
        out.pack("I", len(frames), align=4)
        runs: list[tuple[int, int]] = []
        poses = np.asarray(poses, dtype=np.float64).reshape(len(frames), 7)
        #: rotor origins and thrust axes in their TF frames
        self._origin = poses[:, :3].copy()
        self._axis = np.array([quat_rotate(p[3:], np.array([0.0, 0.0, 1.0])) for p in poses])
        self._axis = self._axis.reshape(len(frames), 3)
        for i, frame in enumerate(frames):
            origin = tuple(float(x) for x in self._origin[i])
            stamp, z = _marker(
                out,
                frame_id=frame,
                ns="thrust",
                marker_id=i,
                marker_type=MARKER_ARROW,
                pose=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0),
                scale=THRUST_ARROW_SIZE,
                color=THRUST_COLOR,
                points=(origin, origin),
            )
            runs.extend(((stamp, 8), (z - 16, 24)))  # the stamp and the arrow's end point
        self._scale = float(scale)
        self.n_rotors = len(frames)
        row = np.dtype([("sec", "<i4"), ("nsec", "<u4"), ("end", "<f8", (3,))])
        self._template = _Template(out, runs, row)
        self._row = row

    def encode(self, t_ns: int, thrust: np.ndarray) -> bytes:
        """Message at ``t_ns`` [ns] for thrusts ``thrust`` ``(Nr,)`` [N]."""
        rows = _stamp_rows(t_ns, self.n_rotors, self._row)
        rows["end"] = self._origin + self._axis * (self._scale * np.asarray(thrust))[:, None]
        return self._template.fill(rows)


#: Link colour (RGBA): grey-blue.
LINK_COLOR = (0.35, 0.45, 0.6, 1.0)
#: Link line width [m].
LINK_WIDTH = 0.02


def encode_link_markers(t_ns: int, segments: Sequence[tuple[str, Sequence[float]]]) -> bytes:
    """``MarkerArray`` of the links as lines (written once, frame-locked).

    Args:
        t_ns: stamp [ns].
        segments: ``(parent frame, child origin in it [m])``: a line from the parent frame's
            origin to the child's, one ``LINE_LIST`` marker (namespace ``links``) each.
    """
    out = _Builder()
    out.pack("I", len(segments), align=4)
    runs: list[tuple[int, int]] = []
    for i, (frame, end) in enumerate(segments):
        stamp, _ = _marker(
            out,
            frame_id=frame,
            ns="links",
            marker_id=i,
            marker_type=MARKER_LINE_LIST,
            pose=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0),
            scale=(LINK_WIDTH, 0.0, 0.0),
            color=LINK_COLOR,
            points=((0.0, 0.0, 0.0), tuple(float(x) for x in end)),
        )
        runs.append((stamp, 8))
    row = np.dtype([("sec", "<i4"), ("nsec", "<u4")])
    return _Template(out, runs, row).fill(_stamp_rows(t_ns, len(segments), row))
