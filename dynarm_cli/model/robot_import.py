"""Import a robot file in the jsk_aerial_robot convention (DRAGON, HYDRUS …) as a dynarm robot.

The convention (docs/robots.md, "`dynarm robot import`: the jsk_aerial_robot convention"):

* each rotor is a ``continuous`` joint ``rotor<N>`` whose child link ``thrust<N>`` is the rotor
  frame (thrust along its +z); the joint's ``<limit lower upper>`` is the thrust range [N] and the
  sign of its axis (±z) the spin direction;
* its thrust-vectoring joints are the revolute joints between the nearest ancestor link named
  ``link<k>`` (the skeleton link carrying it) and the rotor (e.g. gimbal roll, then pitch);
* every other revolute joint is a skeleton joint; the rotor joints are locked (welded at angle 0):
  the propellers are not degrees of freedom of the arm.

σ_i = −m · sign(a_z,i) with m the moment ratio (default :data:`DEFAULT_MOMENT_RATIO`): an axis
along +z spins the propeller counter-clockwise seen from above, its drag reacts clockwise on the
link. A file carrying jsk's ``<m_f_rate value=…/>`` gets jsk's own σ_i = m_f_rate · sign(a_z,i)
unless a moment ratio is given. Anything else (a continuous joint not named ``rotor<N>``, a rotor
without its ``thrust<N>``, a tilted rotor axis, a floating, planar or prismatic joint …) is a one-
line :class:`~dynarm_cli.errors.RobotModelError` naming the joint. Nothing here prints.
"""

from __future__ import annotations

import itertools
import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from dynarm_cli.errors import RobotModelError
from dynarm_cli.model.robot_spec import JointEntry, RobotSpec, RotorEntry
from dynarm_cli.model.urdf_tree import UrdfJoint, UrdfTree, parse_urdf_tree
from dynarm_cli.model.xacro_file import RobotDescription, load_robot_description

#: Default moment ratio m [m] (counter-torque per thrust): dynarm3's 9-inch propeller.
DEFAULT_MOMENT_RATIO = 0.0156

_ROTOR = re.compile(r"^rotor(\d+)$")
_SKELETON_LINK = re.compile(r"^link\d+$")
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
#: Vectoring-joint axes dynarm's eq. (8) handles: unit +x (roll), then unit +y (pitch).
_GIMBAL_AXES = {(1.0, 0.0, 0.0): "x", (0.0, 1.0, 0.0): "y"}
_GIMBALS = {(), ("x",), ("x", "y")}


@dataclass(frozen=True)
class ImportedRotor:
    """What the import read for one rotor."""

    joint: str  # rotor<N>
    frame: str  # thrust<N>
    skeleton_link: str  # link<k> carrying its vectoring joints
    spin: int  # +1: axis +z (counter-clockwise seen from above), -1: axis -z


@dataclass(frozen=True)
class RobotImport:
    """A dynarm robot spec guessed from a robot file, with the guesses spelled out."""

    spec: RobotSpec
    source: Path
    description: RobotDescription
    rotors: tuple[ImportedRotor, ...]
    sigma_rule: str  # how sigma was set, one sentence
    end_effector_reason: str  # why this end-effector frame, one sentence


def _err(source: Path, msg: str) -> RobotModelError:
    return RobotModelError(f"{source}: {msg}")


def _limits_entry(j: UrdfJoint, source: Path, role: str) -> JointEntry:
    """Torque and velocity limits of a revolute joint from ``<limit effort velocity>``."""
    for attr, value, unit in (("effort", j.effort, "N·m"), ("velocity", j.velocity, "rad/s")):
        if value is None or value <= 0:
            got = "missing" if value is None else f"{value:g}"
            raise _err(
                source,
                f"joint {j.name} ({role}): <limit {attr}> {got} (allowed: > 0 {unit}; the import "
                "uses it as the joint's limit)",
            )
    assert j.effort is not None and j.velocity is not None
    return JointEntry(name=j.name, rated_torque=j.effort, peak_torque=j.effort, velocity=j.velocity)


def _check_joint_types(tree: UrdfTree, source: Path) -> list[UrdfJoint]:
    """The rotor joints, in the order of N; every other joint type is checked."""
    rotors: list[tuple[int, UrdfJoint]] = []
    for j in tree.joints:
        m = _ROTOR.match(j.name)
        if j.type in ("floating", "planar"):
            raise _err(
                source,
                f"joint {j.name}: type {j.type} not supported (dynarm models fixed-root arms: "
                "allowed revolute, continuous rotor<N>, fixed)",
            )
        if j.type == "prismatic":
            raise _err(
                source,
                f"joint {j.name}: type prismatic not supported (allowed: revolute, continuous "
                "rotor<N>, fixed)",
            )
        if j.type == "continuous" and not m:
            raise _err(
                source,
                f"joint {j.name}: a continuous joint not named rotor<N> (the convention: every "
                "continuous joint is a rotor rotor<N> turning link thrust<N>)",
            )
        if m and j.type != "continuous":
            raise _err(
                source,
                f"joint {j.name}: named like a rotor but of type {j.type} (the convention: "
                "rotor<N> is a continuous joint)",
            )
        if j.type != "fixed" and not _NAME.match(j.name):
            raise _err(
                source,
                f"joint {j.name!r}: name is not an identifier (dynarm keys logs, scenarios and "
                "reports by joint name: a letter or _ followed by letters, digits or _)",
            )
        if m:
            rotors.append((int(m.group(1)), j))
    if not rotors:
        raise _err(
            source,
            "no rotor: no continuous joint rotor<N> with child link thrust<N> (the "
            "jsk_aerial_robot convention; a robot without it needs a hand-written robot.yaml)",
        )
    rotors.sort(key=lambda item: item[0])
    for (n1, j1), (n2, j2) in itertools.pairwise(rotors):
        if n1 == n2:
            raise _err(source, f"joints {j1.name} and {j2.name}: two rotors with index {n1}")
    return [j for _, j in rotors]


def _rotor_data(j: UrdfJoint, tree: UrdfTree, source: Path) -> tuple[int, float, float]:
    """(spin ±1, thrust_min [N], thrust_max [N]) of rotor joint ``j``."""
    suffix = j.name[len("rotor") :]
    frame = f"thrust{suffix}"
    if j.child != frame:
        raise _err(
            source,
            f"joint {j.name}: child link is {j.child}, not {frame} (the convention: rotor<N> "
            "turns link thrust<N>, the rotor frame)",
        )
    norm = math.sqrt(sum(a * a for a in j.axis))
    ax = tuple(a / norm for a in j.axis) if norm > 0 else j.axis
    if norm == 0 or abs(ax[0]) > 1e-9 or abs(ax[1]) > 1e-9:
        axis = " ".join(f"{a:g}" for a in j.axis)
        raise _err(
            source,
            f"joint {j.name}: axis ({axis}) is not along ±z of {frame} (the thrust axis is the "
            "rotor frame's +z; the axis sign gives the spin direction)",
        )
    if j.lower is None or j.upper is None:
        raise _err(
            source,
            f"joint {j.name}: no <limit lower=… upper=…> (the convention: the rotor's thrust "
            "range [N])",
        )
    if j.lower < 0 or j.upper <= j.lower:
        raise _err(
            source,
            f"joint {j.name}: thrust range <limit lower={j.lower:g} upper={j.upper:g}> (allowed: "
            "0 <= lower < upper [N]; rotors push along +z only)",
        )
    for below in tree.joints_below(frame):
        if below.type != "fixed":
            raise _err(
                source,
                f"joint {below.name}: moves with propeller {j.name} (only fixed joints may hang "
                f"below {frame})",
            )
    return (1 if ax[2] > 0 else -1), j.lower, j.upper


def _vectoring_chain(rotor: UrdfJoint, tree: UrdfTree, source: Path) -> tuple[str, list[UrdfJoint]]:
    """(skeleton link, vectoring joints from it outwards) of a rotor."""
    chain: list[UrdfJoint] = []
    link = rotor.parent
    while not _SKELETON_LINK.match(link):
        pj = tree.parent_joint(link)
        if pj is None:
            raise _err(
                source,
                f"joint {rotor.name}: no ancestor link named link<k> (the convention mounts each "
                "rotor, through its vectoring joints, on a skeleton link link<k>)",
            )
        if pj.type != "fixed":
            chain.append(pj)
        link = pj.parent
    chain.reverse()
    on_path = {j.name for j in chain} | {rotor.name}
    axes: list[str] = []
    for j in chain:
        if j.type != "revolute":  # only another rotor gets here: other types were refused
            raise _err(
                source,
                f"joint {j.name}: a {j.type} joint between {link} and {rotor.name} (only "
                "revolute vectoring joints may carry a rotor)",
            )
        for below in tree.joints_below(j.child):
            if below.type != "fixed" and below.name not in on_path:
                raise _err(
                    source,
                    f"joint {j.name}: between {link} and {rotor.name}, it also moves joint "
                    f"{below.name} (a vectoring joint may move only its rotor)",
                )
        axis = _GIMBAL_AXES.get(j.axis)
        if axis is None:
            raise _err(
                source,
                f"joint {j.name}: vectoring axis ({' '.join(f'{a:g}' for a in j.axis)}) is not "
                "1 0 0 (roll) or 0 1 0 (pitch) (dynarm's vectoring rule, eq. 8)",
            )
        axes.append(axis)
    if tuple(axes) not in _GIMBALS:
        names = ", ".join(j.name for j in chain)
        raise _err(
            source,
            f"joints {names}: gimbal axes {'-'.join(axes)} of {rotor.name} not supported "
            "(allowed: x, or x then y: roll about the link x, then pitch)",
        )
    return link, chain


def _moved_by(tree: UrdfTree, link: str) -> set[str]:
    return {j.name for j in tree.path_to_root(link)}


def _end_effector(
    tree: UrdfTree, skeleton: list[UrdfJoint], not_skeleton: set[str], ee: str | None, source: Path
) -> tuple[str, str]:
    """(end-effector link, the reason it was chosen)."""
    if ee is not None:
        if ee not in tree.links:
            raise _err(source, f"end-effector frame {ee}: no such link in the file")
        bad = sorted(_moved_by(tree, ee) & not_skeleton)
        if bad:
            raise _err(
                source,
                f"end-effector frame {ee}: moved by {bad[0]}, not a skeleton joint (the end "
                "effector must sit on the skeleton)",
            )
        return ee, f"link {ee}: chosen by the user (--ee)"
    names = {j.name for j in skeleton}
    tips = [j for j in skeleton if not any(b.name in names for b in tree.joints_below(j.child))]
    if len(tips) != 1:
        links = ", ".join(j.child for j in tips)
        raise _err(
            source,
            f"the skeleton chain branches (tip links {links}): choose the end-effector frame "
            "(dynarm robot import --ee FRAME)",
        )
    tip = tips[0].child
    chain = " -> ".join(j.name for j in reversed(tree.path_to_root(tip)) if j.name in names)
    fixed: list[str] = []
    stack = [tip]
    while stack:
        link = stack.pop()
        children = tree.child_joints(link)
        if link != tip and not children:
            fixed.append(link)
        stack.extend(j.child for j in reversed(children) if j.type == "fixed")
    if not fixed:
        return tip, (
            f"link {tip}: the tip link of the skeleton chain ({chain}); no link is fixed to it, "
            "so the end effector is its joint's origin, not its far end (--ee FRAME to change)"
        )
    others = f"; other fixed links: {', '.join(fixed[1:])}" if len(fixed) > 1 else ""
    return fixed[0], (
        f"link {fixed[0]}: fixed to the tip link {tip} of the skeleton chain ({chain}){others}"
    )


def _robot_name(tree: UrdfTree, source: Path, name: str | None) -> str:
    if name is not None:
        if not _NAME.match(name):
            raise RobotModelError(
                f"robot name {name!r}: not an identifier (allowed: a letter or _ followed by "
                "letters, digits or _)"
            )
        return name
    if _NAME.match(tree.robot_name):
        return tree.robot_name
    stem = source.name.split(".")[0]
    cleaned = re.sub(r"\W", "_", stem) or "robot"
    return cleaned if _NAME.match(cleaned) else f"robot_{cleaned}"


def import_robot(
    source: Path,
    output: Path,
    xacro_args: Mapping[str, str] | None = None,
    moment_ratio: float | None = None,
    end_effector: str | None = None,
    name: str | None = None,
) -> RobotImport:
    """Read a URDF/xacro robot file in the jsk_aerial_robot convention as a dynarm robot spec.

    Args:
        source: the URDF or xacro file.
        output: where the robot file will be written (``urdf`` is written relative to it).
        xacro_args: xacro arguments.
        moment_ratio: m [m] > 0, σ_i = −m·sign(a_z); ``None``: the file's ``<m_f_rate>``, else
            :data:`DEFAULT_MOMENT_RATIO`.
        end_effector: end-effector link; ``None``: chosen from the skeleton's tip.
        name: robot name; ``None``: the URDF's ``<robot name>``.

    Raises:
        RobotModelError: unknown or mixed conventions, bad limits, xacro errors (one line).
    """
    source = Path(source).resolve()
    if moment_ratio is not None and not (math.isfinite(moment_ratio) and moment_ratio > 0):
        raise RobotModelError(
            f"moment ratio {moment_ratio:g}: allowed > 0 m (the sign of sigma comes from the axis)"
        )
    description = load_robot_description(source, xacro_args)
    tree = parse_urdf_tree(description.urdf_xml, str(source))
    rotor_joints = _check_joint_types(tree, source)
    rotors: list[RotorEntry] = []
    imported: list[ImportedRotor] = []
    vectoring: set[str] = set()
    if moment_ratio is None and tree.m_f_rate is not None:
        sigma_of = tree.m_f_rate
        rule = (
            f"sigma = m_f_rate * sign(axis z) with the file's <m_f_rate value={tree.m_f_rate:g}> "
            "(jsk_aerial_robot's own rule; --moment-ratio m overrides it)"
        )
    else:
        m = DEFAULT_MOMENT_RATIO if moment_ratio is None else moment_ratio
        sigma_of = -m
        how = " (the default: dynarm3's 9-inch propeller)" if moment_ratio is None else ""
        rule = (
            f"sigma = -m * sign(axis z) with moment ratio m = {m:g} m{how}: axis +z spins the "
            "propeller counter-clockwise seen from above, its drag turns the link clockwise"
        )
    for j in rotor_joints:
        spin, lo, hi = _rotor_data(j, tree, source)
        link, chain = _vectoring_chain(j, tree, source)
        vectoring.update(v.name for v in chain)
        rotors.append(
            RotorEntry(
                name=j.child,
                frame=j.child,
                thrust_min=lo,
                thrust_max=hi,
                sigma=sigma_of * spin + 0.0,  # + 0.0: no signed zero for m_f_rate 0
                vectoring_joints=tuple(_limits_entry(v, source, "vectoring") for v in chain),
            )
        )
        imported.append(ImportedRotor(j.name, j.child, link, spin))
    locked = {j.name for j in rotor_joints}
    skeleton = [j for j in tree.joints if j.type == "revolute" and j.name not in vectoring | locked]
    if not skeleton:
        raise _err(source, "no skeleton joint: every revolute joint is a vectoring joint")
    ee, reason = _end_effector(tree, skeleton, vectoring | locked, end_effector, source)
    out_dir = Path(output).resolve().parent
    # Relative (the pair moves together) unless the two share no directory but the root.
    shared = os.path.commonpath([source, out_dir]) != source.anchor
    rel = os.path.relpath(source, out_dir) if shared else str(source)
    spec = RobotSpec(
        name=_robot_name(tree, source, name),
        urdf=Path(rel).as_posix(),
        xacro_args=dict(description.xacro_args),
        end_effector_frame=ee,
        skeleton_joints=tuple(_limits_entry(j, source, "skeleton") for j in skeleton),
        locked_joints=tuple(j.name for j in rotor_joints),
        rotors=tuple(rotors),
    )
    from dynarm_cli.model.robot import RobotModel  # Pinocchio: the final check only

    try:
        RobotModel(spec, Path(output).resolve(), description=description)
    except RobotModelError as exc:
        raise _err(source, f"the imported robot does not load: {exc}") from exc
    return RobotImport(spec, source, description, tuple(imported), rule, reason)
