"""Flight columns of a dynarm log's table (``base: floating`` logs; docs/log-format.md, "Flight").

Appended by :func:`~dynarm_cli.runs.export.export_log` after the joint and end-effector columns:

* ``base_pos.{x,y,z}`` [m] (world frame), ``base_quat.{x,y,z,w}`` (R_WB), and
  ``base_twist.{vx,vy,vz,wx,wy,wz}`` [m/s, rad/s] in the **base** frame (Pinocchio's free-flyer
  convention: v_B = R_WBᵀ ṗ_W, ω_B = R_WBᵀ ω_W) — the state the flight ID used;
* their twins ``base_pos_target``, ``base_quat_target``, ``base_twist_target`` and, in a
  simulation, ``base_pos_meas``, ``base_quat_meas``, ``base_twist_meas`` (the DART state);
* ``thrust_vec.<rotor>.{x,y,z}`` [N], world frame.

``q_meas.<joint>`` / ``qd_meas.<joint>`` stay joints only.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dynarm_cli.log.flight_channels import read_flight_series
from dynarm_cli.log.records import LogData

QUAT = ("x", "y", "z", "w")
TWIST = ("vx", "vy", "vz", "wx", "wy", "wz")
XYZ = ("x", "y", "z")


def is_flight_log(log: LogData) -> bool:
    """True for a log of a ``base: floating`` run read from a file."""
    return log.path is not None and log.meta.settings.get("base") == "floating"


def flight_table(log: LogData) -> tuple[list[str], np.ndarray]:
    """(columns, (N, len(columns)) values) of the flight channels of ``log`` (module docstring)."""
    assert log.path is not None
    series = read_flight_series(Path(log.path), log.meta.rotor_names)
    n = log.n_steps
    columns: list[str] = []
    blocks: list[np.ndarray] = []
    for suffix in ("", "_target", "_meas"):
        pose_key, twist_key = f"base_pose{suffix}", f"base_twist{suffix}"
        if pose_key not in series.fields:
            continue
        pose, twist = series[pose_key][:n], series[twist_key][:n]
        columns += [f"base_pos{suffix}.{a}" for a in XYZ]
        columns += [f"base_quat{suffix}.{a}" for a in QUAT]
        columns += [f"base_twist{suffix}.{a}" for a in TWIST]
        blocks += [pose, twist]
    thrust = series["thrust_vec"][:n]
    for i, name in enumerate(log.meta.rotor_names):
        columns += [f"thrust_vec.{name}.{a}" for a in XYZ]
        blocks.append(thrust[:, i, :])
    return columns, np.hstack([b.reshape(n, -1) for b in blocks])
