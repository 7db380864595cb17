"""The robot's frame tree for ``/tf``: from the Pinocchio model the run used, batched over steps.

Each URDF joint is one TF edge parent link → child link. A fixed joint's transform is constant
(``/tf_static``); a movable joint ``j`` (every one is a 1-DoF revolute joint, see
:class:`~dynarm_cli.model.robot.RobotModel`) has

    T(q_j) = A_j · Rot(axis_j, q_j) · B_j,

``A_j`` the parent link's frame to the joint frame at ``q_j = 0`` (Pinocchio's
``jointPlacements[j]`` seen from the parent link's body frame), ``B_j`` the child link's body
frame in the joint frame (the identity for a URDF). Translation and rotation are then computed
for all steps and joints in one batched numpy pass. Composing the edges from ``world`` gives
Pinocchio's ``oMf`` of every link (``tests/test_log_scene.py``, to 1e-9 m).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from dynarm_cli.log.channels import WORLD_FRAME
from dynarm_cli.log.scene import RobotScene
from dynarm_cli.model.robot import FloatArray, RobotModel
from dynarm_cli.model.urdf_tree import dynamics_urdf, parse_urdf_tree
from dynarm_cli.quaternion import quat_multiply, quat_rotate

__all__ = ["robot_scene", "se3_row"]


def se3_row(m: pin.SE3) -> FloatArray:
    """``[x, y, z, qx, qy, qz, qw]`` of a Pinocchio placement."""
    quat = pin.Quaternion(m.rotation).normalized()
    return np.array([*m.translation, quat.x, quat.y, quat.z, quat.w], dtype=np.float64)


def _joint_axis(model: pin.Model, jid: int) -> FloatArray:
    """Unit rotation axis of revolute joint ``jid`` in its own frame."""
    data = model.createData()
    q = pin.neutral(model)
    q[model.idx_qs[jid]] = 1.0
    pin.forwardKinematics(model, data, q)
    motion = model.jointPlacements[jid].inverse() * data.liMi[jid]
    return np.asarray(pin.log3(motion.rotation), dtype=np.float64)


def _left_matrix(quat: np.ndarray) -> np.ndarray:
    """``(E, 4, 4)`` matrices ``L`` with ``L @ b`` = ``quat ⊗ b`` (``[x, y, z, w]`` order)."""
    x, y, z, w = np.moveaxis(quat, -1, 0)
    return np.moveaxis(
        np.array(
            [
                [w, -z, y, x],
                [z, w, -x, y],
                [-y, x, w, z],
                [-x, -y, -z, w],
            ]
        ),
        (0, 1),
        (-2, -1),
    )


class _MovingEdges:
    """``q (N, Nq) → (N, E, 7)`` transforms of the movable edges (see the module docstring).

    With ``B_j`` the identity (every URDF), the edge rotation ``A_j ⊗ [axis_j sin(q_j/2),
    cos(q_j/2)]`` is ``sin(q_j/2) U_j + cos(q_j/2) V_j`` with constant ``U_j``, ``V_j`` and the
    translation is constant: a handful of vector operations per call, whatever ``N``.
    """

    def __init__(self, q_index: np.ndarray, a: np.ndarray, axis: np.ndarray, b: np.ndarray):
        self.q_index = q_index  # (E,) index of each edge's joint in q
        self.a = a  # (E, 7)
        self.axis = axis  # (E, 3)
        self.b = b  # (E, 7)
        identity = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
        self.b_identity = bool(np.array_equal(b, np.broadcast_to(identity, b.shape)))
        left = _left_matrix(a[:, 3:])  # (E, 4, 4)
        axis4 = np.concatenate((axis, np.zeros((len(axis), 1))), axis=1)
        self.u = np.einsum("eij,ej->ei", left, axis4)
        self.v = left[:, :, 3]

    def __call__(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=np.float64)
        half = 0.5 * q.reshape(-1, q.shape[-1])[:, self.q_index]  # (N, E)
        rot = np.sin(half)[..., None] * self.u + np.cos(half)[..., None] * self.v  # A ⊗ Rot
        out = np.empty((*half.shape, 7))
        if self.b_identity:
            out[..., :3] = self.a[:, :3]
            out[..., 3:] = rot
        else:
            out[..., :3] = self.a[:, :3] + quat_rotate(
                rot, np.broadcast_to(self.b[:, :3], rot[..., :3].shape)
            )
            out[..., 3:] = quat_multiply(rot, self.b[:, 3:])
        return out


def _body(model: pin.Model, link: str) -> int:
    fid = model.getFrameId(link, pin.FrameType.BODY)
    if fid >= model.nframes:  # pragma: no cover - a URDF link is always a body frame
        raise ValueError(f"link {link} is not a body frame of the model")
    return int(fid)


def _rotor_anchor(model: pin.Model, links: set[str], frame_id: int) -> tuple[str, FloatArray]:
    """The TF frame a rotor is drawn in and the rotor's pose in it."""
    frame = model.frames[frame_id]
    if frame.type == pin.FrameType.BODY and frame.name in links:
        return frame.name, se3_row(pin.SE3.Identity())
    bodies = [
        f
        for f in model.frames
        if f.type == pin.FrameType.BODY and f.name in links and f.parentJoint == frame.parentJoint
    ]
    # the link the joint moves (placement identity) first, then any link on the same joint
    bodies.sort(key=lambda f: not f.placement.isIdentity())
    link = bodies[0]
    return link.name, se3_row(link.placement.inverse() * frame.placement)


def robot_scene(robot: RobotModel, thrust_scale: float = 0.01) -> RobotScene:
    """The :class:`~dynarm_cli.log.scene.RobotScene` of ``robot``.

    ``/robot_description`` is the robot's URDF with its locked joints welded (the tree the
    dynamics use) and its geometry kept, so a viewer draws what the file draws.

    Args:
        robot: the run's robot.
        thrust_scale: thrust arrow length per newton [m/N].
    """
    source = str(robot.urdf_path)
    urdf = dynamics_urdf(
        robot.description.urdf_xml, robot.spec.locked_joints, source, keep_geometry=True
    )
    tree = parse_urdf_tree(urdf, source)
    model = robot.model
    static_edges: list[tuple[str, str]] = []
    static_rows: list[FloatArray] = []
    if tree.root != WORLD_FRAME:
        static_edges.append((WORLD_FRAME, tree.root))
        static_rows.append(se3_row(pin.SE3.Identity()))
    moving: list[tuple[str, str]] = []
    joints: list[str] = []
    q_index: list[int] = []
    a_rows: list[FloatArray] = []
    axes: list[FloatArray] = []
    b_rows: list[FloatArray] = []
    for j in tree.joints:
        fp, fc = model.frames[_body(model, j.parent)], model.frames[_body(model, j.child)]
        if j.type == "fixed":
            static_edges.append((j.parent, j.child))
            static_rows.append(se3_row(fp.placement.inverse() * fc.placement))
            continue
        jid = int(model.getJointId(j.name))
        if fc.parentJoint != jid or model.parents[jid] != fp.parentJoint:  # pragma: no cover
            raise ValueError(f"joint {j.name}: the model's tree differs from the URDF's")
        moving.append((j.parent, j.child))
        joints.append(j.name)
        q_index.append(robot.index[j.name])
        a_rows.append(se3_row(fp.placement.inverse() * model.jointPlacements[jid]))
        axes.append(_joint_axis(model, jid))
        b_rows.append(se3_row(fc.placement))
    placements = _MovingEdges(
        np.array(q_index, dtype=np.intp),
        np.array(a_rows).reshape(-1, 7),
        np.array(axes).reshape(-1, 3),
        np.array(b_rows).reshape(-1, 7),
    )
    neutral = placements(np.zeros((1, robot.nq)))[0]
    segments = tuple(
        (parent, (float(x[0]), float(x[1]), float(x[2])))
        for (parent, _), x in zip((*static_edges, *moving), (*static_rows, *neutral), strict=True)
        if float(np.linalg.norm(x[:3])) > 1e-9
    )
    links = set(tree.links)
    anchors = [_rotor_anchor(model, links, r.frame_id) for r in robot.rotors]
    return RobotScene(
        urdf_xml=urdf,
        root_frame=WORLD_FRAME,
        static_edges=tuple(static_edges),
        static_transforms=np.array(static_rows).reshape(-1, 7),
        moving_edges=tuple(moving),
        moving_joints=tuple(joints),
        placements=placements,
        rotor_frames=tuple(a[0] for a in anchors),
        rotor_poses=np.array([a[1] for a in anchors]).reshape(-1, 7),
        link_segments=segments,
        thrust_scale=thrust_scale,
    )
