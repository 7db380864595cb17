"""What a dynarm log needs to draw the robot in Foxglove: the URDF and its frame tree.

A :class:`RobotScene` is plain data (no dynamics library): the URDF text written once on
``/robot_description``, the fixed transforms written once on ``/tf_static``, the movable
parent → child edges written on ``/tf`` with a function that gives their transforms for joint
positions (in one batched pass), and where each rotor sits, for the thrust arrows on
``/dynarm/thrust_markers``. :func:`dynarm_cli.model.tf_tree.robot_scene` builds it from the
Pinocchio model the run used; :class:`~dynarm_cli.log.mcap_writer.McapLogWriter` writes it.

Transforms are ``(7,)`` rows ``[x, y, z, qx, qy, qz, qw]``: the child frame's origin [m] and
orientation (unit quaternion, ``tf2``'s ``x, y, z, w`` order) in the parent frame.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

#: ``(N, Nq)`` joint positions [rad] → ``(N, E, 7)`` transforms of the movable edges.
EdgePlacements = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True, eq=False)
class RobotScene:
    """The robot as ``/robot_description``, ``/tf_static``, ``/tf`` and thrust markers.

    Attributes:
        urdf_xml: the URDF text (the kinematic tree the run used; locked joints welded).
        root_frame: the frame every transform hangs from (``world``).
        static_edges: ``(parent, child)`` frame names of the fixed edges (``world`` → root
            link first).
        static_transforms: ``(S, 7)`` transforms of :attr:`static_edges`.
        moving_edges: ``(parent, child)`` link names of the movable joints, in
            :attr:`moving_joints` order.
        moving_joints: the URDF joint of each moving edge.
        placements: ``q (N, Nq) [rad] → (N, E, 7)`` transforms of :attr:`moving_edges`; ``q``
            in the log's joint order.
        rotor_frames: the TF frame each rotor's arrow is drawn in (one per rotor, log order).
        rotor_poses: ``(Nr, 7)`` pose of each rotor frame (thrust along its +z) in its TF frame.
        link_segments: ``(parent frame, child origin in it [m])`` of every edge with an
            offset, drawn as lines on ``/dynarm/link_markers``.
        thrust_scale: arrow length per newton of thrust [m/N].
    """

    urdf_xml: str
    root_frame: str
    static_edges: tuple[tuple[str, str], ...]
    static_transforms: np.ndarray
    moving_edges: tuple[tuple[str, str], ...]
    moving_joints: tuple[str, ...]
    placements: EdgePlacements
    rotor_frames: tuple[str, ...]
    rotor_poses: np.ndarray
    link_segments: tuple[tuple[str, tuple[float, float, float]], ...] = ()
    thrust_scale: float = 0.01

    def __post_init__(self) -> None:
        """Check the array shapes against the name lists.

        Raises:
            ValueError: a transform array whose shape does not fit its edges or rotors.
        """
        st = np.asarray(self.static_transforms, dtype=np.float64).reshape(-1, 7)
        if st.shape[0] != len(self.static_edges):
            raise ValueError(f"{st.shape[0]} static transforms for {len(self.static_edges)} edges")
        poses = np.asarray(self.rotor_poses, dtype=np.float64).reshape(-1, 7)
        if poses.shape[0] != len(self.rotor_frames):
            raise ValueError(f"{poses.shape[0]} rotor poses for {len(self.rotor_frames)} rotors")
        if len(self.moving_joints) != len(self.moving_edges):
            raise ValueError("one joint name per moving edge")
        if not self.thrust_scale > 0.0:
            raise ValueError(f"thrust_scale must be > 0 [m/N], got {self.thrust_scale!r}")
        object.__setattr__(self, "static_transforms", st)
        object.__setattr__(self, "rotor_poses", poses)

    @property
    def frames(self) -> tuple[str, ...]:
        """Every TF frame: the root, then each child in edge order (static, then moving)."""
        out = [self.root_frame]
        for _, child in (*self.static_edges, *self.moving_edges):
            if child not in out:
                out.append(child)
        return tuple(out)
