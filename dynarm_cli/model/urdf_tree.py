"""The kinematic tree of a URDF text, and the URDF both engines load.

:func:`parse_urdf_tree` reads links and joints (type, parent, child, axis, ``<limit>``) without
any dynamics library, for the robot-file import. :func:`dynamics_urdf` writes the URDF text that
Pinocchio and DART both load: the locked joints welded (``type="fixed"`` at angle 0, so they are no
degrees of freedom: the propellers of an imported robot) and the visual and collision geometry
dropped (dynarm simulates no contact; a ``package://`` mesh would not resolve without ROS).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from dataclasses import dataclass

from dynarm_cli.errors import RobotModelError

#: URDF joint types that move (1 DoF, or more for floating/planar).
MOVABLE_TYPES = ("revolute", "continuous", "prismatic", "floating", "planar")
JOINT_TYPES = (*MOVABLE_TYPES, "fixed")


@dataclass(frozen=True)
class UrdfJoint:
    """One ``<joint>`` of a URDF. Limits are ``None`` where the file gives none."""

    name: str
    type: str
    parent: str
    child: str
    axis: tuple[float, float, float]  # as written (URDF default (1, 0, 0))
    lower: float | None  # [rad] or, for a rotor, [N]
    upper: float | None
    effort: float | None  # [N·m]
    velocity: float | None  # [rad/s]


@dataclass(frozen=True)
class UrdfTree:
    """Links and joints of one URDF, with the tree relations the import needs."""

    robot_name: str
    links: tuple[str, ...]
    joints: tuple[UrdfJoint, ...]  # in document order
    root: str
    m_f_rate: float | None  # jsk_aerial_robot's <m_f_rate value=…/> [m], when present

    def joint(self, name: str) -> UrdfJoint:
        """The joint named ``name``."""
        return next(j for j in self.joints if j.name == name)

    def parent_joint(self, link: str) -> UrdfJoint | None:
        """The joint whose child is ``link`` (``None`` for the root)."""
        return next((j for j in self.joints if j.child == link), None)

    def child_joints(self, link: str) -> tuple[UrdfJoint, ...]:
        """Joints whose parent is ``link``, in document order."""
        return tuple(j for j in self.joints if j.parent == link)

    def joints_below(self, link: str) -> tuple[UrdfJoint, ...]:
        """Every joint of the subtree of ``link``, depth first."""
        out: list[UrdfJoint] = []
        stack = list(reversed(self.child_joints(link)))
        while stack:
            j = stack.pop()
            out.append(j)
            stack.extend(reversed(self.child_joints(j.child)))
        return tuple(out)

    def path_to_root(self, link: str) -> tuple[UrdfJoint, ...]:
        """Joints from ``link`` up to the root, nearest first."""
        out: list[UrdfJoint] = []
        j = self.parent_joint(link)
        while j is not None:
            out.append(j)
            j = self.parent_joint(j.parent)
        return tuple(out)


def _float(el: ET.Element, attr: str, source: str, what: str) -> float | None:
    raw = el.get(attr)
    if raw is None:
        return None
    try:
        value = float(raw)
    except ValueError:
        raise RobotModelError(f"{source}: {what}: {attr}={raw!r} is not a number") from None
    if not math.isfinite(value):
        raise RobotModelError(f"{source}: {what}: {attr}={raw!r} is not finite")
    return value


def _xml_root(xml_text: str, source: str) -> ET.Element:
    try:
        root = ET.fromstring(xml_text)
    except ET.ParseError as exc:
        raise RobotModelError(f"{source}: not well-formed XML: {exc}") from exc
    if root.tag != "robot":
        raise RobotModelError(f"{source}: top-level element is <{root.tag}>, not <robot>")
    return root


def _joint(el: ET.Element, source: str) -> UrdfJoint:
    name = el.get("name", "")
    what = f"joint {name or '(unnamed)'}"
    jtype = el.get("type", "")
    if not name:
        raise RobotModelError(f"{source}: a <joint> has no name")
    if jtype not in JOINT_TYPES:
        raise RobotModelError(
            f"{source}: {what}: type {jtype!r} unknown (allowed: {', '.join(JOINT_TYPES)})"
        )
    links = []
    for tag in ("parent", "child"):
        sub = el.find(tag)
        link = sub.get("link", "") if sub is not None else ""
        if not link:
            raise RobotModelError(f"{source}: {what}: no <{tag} link=…>")
        links.append(link)
    axis = (1.0, 0.0, 0.0)
    ax = el.find("axis")
    if ax is not None and ax.get("xyz") is not None:
        parts = (ax.get("xyz") or "").split()
        try:
            x, y, z = (float(p) for p in parts)
        except ValueError:
            raise RobotModelError(
                f"{source}: {what}: <axis xyz={ax.get('xyz')!r}> is not three numbers"
            ) from None
        axis = (x, y, z)
    lim = el.find("limit")
    values: list[float | None] = [None] * 4
    if lim is not None:
        values = [_float(lim, a, source, what) for a in ("lower", "upper", "effort", "velocity")]
    return UrdfJoint(name, jtype, links[0], links[1], axis, *values)


def parse_urdf_tree(xml_text: str, source: str) -> UrdfTree:
    """The links and joints of a URDF text; structural problems raise :class:`RobotModelError`.

    Args:
        xml_text: URDF text (after xacro expansion).
        source: file name used in error messages.
    """
    root = _xml_root(xml_text, source)
    links = tuple(el.get("name", "") for el in root.findall("link"))
    if not links:
        raise RobotModelError(f"{source}: no <link>")
    joints = tuple(_joint(el, source) for el in root.findall("joint"))
    known = set(links)
    seen_children: set[str] = set()
    for j in joints:
        for link in (j.parent, j.child):
            if link not in known:
                raise RobotModelError(f"{source}: joint {j.name}: link {link} is not defined")
        if j.child in seen_children:
            raise RobotModelError(f"{source}: joint {j.name}: link {j.child} has two parents")
        seen_children.add(j.child)
    roots = [link for link in links if link not in seen_children]
    if len(roots) != 1:
        raise RobotModelError(
            f"{source}: {len(roots)} root links ({', '.join(roots) or 'a cycle'}); "
            "a robot is one tree"
        )
    mf = root.find("m_f_rate")
    m_f_rate = _float(mf, "value", source, "<m_f_rate>") if mf is not None else None
    return UrdfTree(root.get("name", ""), links, joints, roots[0], m_f_rate)


def dynamics_urdf(
    xml_text: str, locked_joints: Iterable[str], source: str, *, keep_geometry: bool = False
) -> str:
    """The URDF text both engines load: ``locked_joints`` welded, geometry dropped.

    Args:
        xml_text: URDF text.
        locked_joints: names of movable joints to weld at angle 0.
        source: file name used in error messages.
        keep_geometry: keep the ``<visual>`` and ``<collision>`` elements (the URDF a log
            carries on ``/robot_description``, for viewers).

    Raises:
        RobotModelError: not well-formed XML, or a locked joint that is missing or already fixed.
    """
    root = _xml_root(xml_text, source)
    by_name = {el.get("name", ""): el for el in root.findall("joint")}
    for name in locked_joints:
        el = by_name.get(name)
        if el is None:
            raise RobotModelError(f"{source}: locked joint {name} is not a joint of the file")
        if el.get("type") not in MOVABLE_TYPES:
            raise RobotModelError(
                f"{source}: locked joint {name} is of type {el.get('type')!r}, not a movable joint"
            )
        el.set("type", "fixed")
        for tag in ("axis", "limit", "dynamics", "mimic", "safety_controller", "calibration"):
            for sub in el.findall(tag):
                el.remove(sub)
    for link in root.findall("link") if not keep_geometry else ():
        for tag in ("visual", "collision"):
            for sub in link.findall(tag):
                link.remove(sub)
    return ET.tostring(root, encoding="unicode")
