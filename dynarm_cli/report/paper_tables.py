"""The paper's Table II (robot parameters) and Table III (ID weight cases) of the report's logs.

Both are read from the logs, never typed in: Table II from the joint and rotor limits in each
log's metadata (and the total mass of its robot model when that loads), Table III from the ID
weights each log was planned or simulated with. Cells are text; the PDF and HTML renderers lay
them out (:class:`TextTable`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from dynarm_cli.report.select import LogInfo

#: Text of a value that does not apply.
NA = "–"


@dataclass(frozen=True)
class TextTable:
    """A table of text cells.

    Attributes:
        key: HTML id (``"table2"``, ``"table3"``).
        title: caption, e.g. ``"Table II: robot parameters (dynarm3)"``.
        header: column headers.
        rows: cells, one list per row.
        note: one line under the table ("" for none).
    """

    key: str
    title: str
    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    note: str = ""


def _g(value: float) -> str:
    """A limit as text (``"∞"`` when unbounded)."""
    return f"{value:.4g}" if math.isfinite(value) else "∞"


def _groups(
    names: Sequence[str], keys: Sequence[tuple[str, ...]]
) -> list[tuple[str, tuple[str, ...]]]:
    """Consecutive names with equal cells merged: ``("gimbal1_roll … gimbal3_pitch (6)", cells)``."""
    out: list[tuple[list[str], tuple[str, ...]]] = []
    for name, cells in zip(names, keys, strict=True):
        if out and out[-1][1] == cells:
            out[-1][0].append(name)
        else:
            out.append(([name], cells))
    return [
        (
            ", ".join(names_)
            if len(names_) <= 2
            else f"{names_[0]} … {names_[-1]} ({len(names_)})",
            cells,
        )
        for names_, cells in out
    ]


def _robot_mass(info: LogInfo) -> float | None:
    """Total mass of the log's robot model [kg], or ``None`` when it does not load."""
    from dynarm_cli.report.kinematics import SnapshotUnavailableError, load_log_robot

    try:
        robot = load_log_robot(info.log)
    except SnapshotUnavailableError:
        return None
    model = robot.model
    return float(sum(model.inertias[i].mass for i in range(model.njoints)))


def table_ii(infos: Sequence[LogInfo]) -> list[TextTable]:
    """Table II of each robot among ``infos`` (its first log's limits), in input order."""
    tables: list[TextTable] = []
    seen: set[str] = set()
    for info in infos:
        meta = info.log.meta
        if meta.robot_name in seen or not meta.joint_names:
            continue
        seen.add(meta.robot_name)
        skeleton = set(meta.skeleton_joints)
        rows: list[tuple[str, ...]] = []
        for kind, pick in (("skeleton joint", True), ("vectoring joint", False)):
            idx = [
                j
                for j, n in enumerate(meta.joint_names)
                if (n in skeleton) == pick or (not skeleton and pick)
            ]
            names = [meta.joint_names[j] for j in idx]
            cells = [
                (
                    _g(float(meta.torque_rated[j])),
                    _g(float(meta.torque_peak[j])),
                    _g(float(meta.velocity_max[j])),
                    NA,
                )
                for j in idx
            ]
            rows.extend((name, kind, *c) for name, c in _groups(names, cells))
        thrust = [
            (NA, NA, NA, f"{_g(float(lo))} … {_g(float(hi))}")
            for lo, hi in zip(meta.thrust_min, meta.thrust_max, strict=True)
        ]
        rows.extend((name, "rotor", *c) for name, c in _groups(list(meta.rotor_names), thrust))
        mass = _robot_mass(info)
        parts = [f"{len(meta.joint_names)} joints ({len(skeleton)} skeleton)"]
        parts.append(f"{len(meta.rotor_names)} rotors")
        if mass is not None:
            parts.append(f"total mass {mass:.2f} kg")
        parts.append(f"limits as logged in {info.label.split(' ', 1)[0]}")
        tables.append(
            TextTable(
                key=f"table2-{meta.robot_name}" if tables else "table2",
                title=f"Table II: robot parameters ({meta.robot_name})",
                header=(
                    "actuator",
                    "kind",
                    "rated torque [N·m]",
                    "peak torque [N·m]",
                    "max velocity [rad/s]",
                    "thrust range [N]",
                ),
                rows=tuple(rows),
                note="; ".join(parts) + ".",
            )
        )
    return tables


def _weight_text(value: str, size: str) -> str:
    """``"10.0"`` → ``"10.0 E_Nr"`` (a scalar weight times the identity), else the value."""
    try:
        number = float(value)
    except ValueError:
        return value or "?"
    return f"{value.strip()} E_{size}" if np.isfinite(number) else value


def table_iii(infos: Sequence[LogInfo]) -> TextTable | None:
    """Table III: each ID weight setting among the plan and sim logs, and which logs use it.

    ``None`` when no log has ID weights (e.g. only robot bags).
    """
    variants: dict[tuple[str, str, str], list[str]] = {}
    for info in infos:
        if info.kind == "robot" or not (info.w_torque or info.w_thrust):
            continue
        variants.setdefault(info.variant, []).append(f"#{info.index}")
    if not variants:
        return None
    order = {"A": 0, "B": 1, "C": 2, "D": 3}
    rows = tuple(
        (
            case or NA,
            _weight_text(w1, "Nq"),
            _weight_text(w2, "Nr"),
            ", ".join(logs),
        )
        for (case, w1, w2), logs in sorted(
            variants.items(), key=lambda kv: (order.get(kv[0][0], 9), kv[1][0])
        )
    )
    return TextTable(
        key="table3",
        title="Table III: weights of the inverse-dynamics QP",
        header=("case", "W1 (joint torque)", "W2 (thrust)", "logs"),
        rows=rows,
        note="E_N: N×N identity (Nq joints, Nr rotors); cases A–D are the paper's Table III.",
    )
