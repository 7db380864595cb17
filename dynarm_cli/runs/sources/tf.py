"""Link frames of a recorded run from its TF messages (``/tf``, ``/tf_static``).

Every source that carries ``tf2_msgs/msg/TFMessage`` (a robot bag through the topic map, a dynarm
log through its own ``/tf``) feeds the transforms into a :class:`TfEdges`; :func:`add_link_frames`
then composes them from the tree's root into the world placement of every frame, batched over
time, and adds them as the quantities ``link_pos`` (labels ``<frame>.x|y|z`` [m]) and
``link_quat`` (``<frame>.qx|qy|qz|qw``, unit quaternion) in the root frame.

The placements are evaluated at every time a dynamic transform was stamped; each edge holds its
latest transform (zero-order hold), static edges (``/tf_static``) hold for the whole run, and a
frame is NaN until every edge on its path to the root has been seen once.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dynarm_cli.quaternion import quat_multiply, quat_rotate
from dynarm_cli.runs.align import Series
from dynarm_cli.runs.dataset import Skipped, TopicUse
from dynarm_cli.runs.sources.collect import Collected

__all__ = ["TfEdges", "add_link_frames", "quat_multiply", "quat_rotate"]

_NS = 1_000_000_000
POS_LABELS = ("x", "y", "z")
QUAT_LABELS = ("qx", "qy", "qz", "qw")


@dataclass
class _Edge:
    parent: str
    static: bool
    t_ns: list[int] = field(default_factory=list)
    rows: list[tuple[float, ...]] = field(default_factory=list)


@dataclass
class TfEdges:
    """The transforms of a run, by child frame (each frame has one parent).

    Attributes:
        edges: child frame → its parent and stamped ``[x, y, z, qx, qy, qz, qw]`` rows.
        topics: TF topics read → message count.
        skipped: what was left out and why (a frame given two parents, ...).
    """

    edges: dict[str, _Edge] = field(default_factory=dict)
    topics: dict[str, int] = field(default_factory=dict)
    skipped: list[Skipped] = field(default_factory=list)

    def add_message(self, topic: str, msg: Any, receive_ns: int, *, static: bool) -> None:
        """Add one decoded ``TFMessage`` (rosbags / mcap_ros2 object); stamps from each
        transform's header (the receive time when zero)."""
        self.topics[topic] = self.topics.get(topic, 0) + 1
        for ts in msg.transforms:
            parent = str(ts.header.frame_id).lstrip("/")
            child = str(ts.child_frame_id).lstrip("/")
            stamp = int(ts.header.stamp.sec) * _NS + int(ts.header.stamp.nanosec)
            tr, rot = ts.transform.translation, ts.transform.rotation
            self.add(
                parent,
                child,
                stamp or receive_ns,
                (tr.x, tr.y, tr.z, rot.x, rot.y, rot.z, rot.w),
                static=static,
            )

    def add(
        self, parent: str, child: str, t_ns: int, row: tuple[float, ...], *, static: bool
    ) -> None:
        """Add one transform of ``child`` in ``parent`` at ``t_ns`` [ns]."""
        edge = self.edges.get(child)
        if edge is None:
            edge = self.edges[child] = _Edge(parent, static)
        elif edge.parent != parent:
            what = f"TF frame {child}"
            reason = f"has two parents ({edge.parent}, {parent}); the transforms from {parent} were dropped"
            if not any(s.what == what for s in self.skipped):
                self.skipped.append(Skipped(what, reason))
            return
        edge.static = edge.static and static
        edge.t_ns.append(int(t_ns))
        edge.rows.append(tuple(float(x) for x in row))


@dataclass(frozen=True)
class _Frames:
    root: str
    names: tuple[str, ...]
    t_ns: np.ndarray  # (M,)
    position: np.ndarray  # (M, L, 3)
    orientation: np.ndarray  # (M, L, 4)


def _root(tf: TfEdges) -> tuple[str, list[str]]:
    """The root with the largest tree, and its frames in parent-before-child order."""
    children: dict[str, list[str]] = {}
    for child, edge in tf.edges.items():
        children.setdefault(edge.parent, []).append(child)
    roots = [p for p in children if p not in tf.edges]
    best: tuple[str, list[str]] = ("", [])
    for root in sorted(roots):
        order: list[str] = []
        stack = list(children.get(root, []))
        while stack:
            frame = stack.pop(0)
            order.append(frame)
            stack.extend(children.get(frame, []))
        if len(order) > len(best[1]):
            best = (root, order)
    return best


def _held(edge: _Edge, times: np.ndarray) -> np.ndarray:
    """``(M, 7)`` latest transform of ``edge`` at each time (NaN before its first)."""
    t = np.asarray(edge.t_ns, dtype=np.int64)
    rows = np.asarray(edge.rows, dtype=np.float64)
    order = np.argsort(t, kind="stable")
    t, rows = t[order], rows[order]
    if edge.static:
        return np.broadcast_to(rows[-1], (times.size, 7))
    idx = np.searchsorted(t, times, side="right") - 1
    out = rows[np.clip(idx, 0, None)].copy()
    out[idx < 0] = np.nan
    return out


def compose(tf: TfEdges) -> _Frames | None:
    """World placements of every frame under the root (``None`` without dynamic transforms)."""
    root, order = _root(tf)
    dynamic = [tf.edges[c] for c in order if not tf.edges[c].static]
    if not order or not dynamic:
        return None
    times = np.unique(np.concatenate([np.asarray(e.t_ns, dtype=np.int64) for e in dynamic]))
    m = times.size
    pos: dict[str, np.ndarray] = {root: np.zeros((m, 3))}
    quat: dict[str, np.ndarray] = {root: np.broadcast_to([0.0, 0.0, 0.0, 1.0], (m, 4))}
    for child in order:
        edge = tf.edges[child]
        rows = _held(edge, times)
        qp = quat[edge.parent]
        pos[child] = pos[edge.parent] + quat_rotate(qp, rows[:, :3])
        quat[child] = quat_multiply(qp, rows[:, 3:])
    return _Frames(
        root=root,
        names=tuple(order),
        t_ns=times,
        position=np.stack([pos[c] for c in order], axis=1),
        orientation=np.stack([quat[c] for c in order], axis=1),
    )


def add_link_frames(collected: Collected, tf: TfEdges, topic: str = "/tf") -> None:
    """Compose ``tf`` and add ``link_pos`` / ``link_quat`` columns (linear resampling) to
    ``collected``, with a :class:`TopicUse` per TF topic; what cannot be used is skipped with
    the reason."""
    collected.skipped.extend(tf.skipped)
    frames = compose(tf)
    if frames is None:
        if tf.topics:
            collected.skipped.append(
                Skipped("link frames", "no dynamic transform on the TF topics")
            )
        return
    outside = sorted(set(tf.edges) - set(frames.names))
    if outside:
        collected.skipped.append(
            Skipped(
                f"TF frames {', '.join(outside)}",
                f"not connected to the root frame {frames.root}",
            )
        )
    for j, name in enumerate(frames.names):
        collected.tf_parents[name] = tf.edges[name].parent
        for k, axis in enumerate(POS_LABELS):
            collected.add(
                "link_pos",
                f"{name}.{axis}",
                topic,
                Series(frames.t_ns, frames.position[:, j, k].copy()),
                "linear",
            )
        for k, axis in enumerate(QUAT_LABELS):
            collected.add(
                "link_quat",
                f"{name}.{axis}",
                topic,
                Series(frames.t_ns, frames.orientation[:, j, k].copy()),
                "linear",
            )
    span = (frames.t_ns[-1] - frames.t_ns[0]) / _NS if frames.t_ns.size > 1 else 0.0
    for name, count in tf.topics.items():
        static = name.endswith("tf_static")
        collected.uses[name] = TopicUse(
            topic=name,
            msgtype="tf2_msgs/msg/TFMessage",
            count=count,
            time_source="header",
            rate_hz=float((frames.t_ns.size - 1) / span) if span > 0 and not static else None,
            quantities=("link_pos", "link_quat"),
            type_source=collected.uses[name].type_source if name in collected.uses else "",
        )
