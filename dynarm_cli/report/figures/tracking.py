"""Fig. 7–9: the simulated tracking, the reference path and the applied torque and thrust."""

from __future__ import annotations

import math

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import Normalize
from matplotlib.figure import FigureBase
from matplotlib.lines import Line2D

from dynarm_cli.log.records import LogData
from dynarm_cli.report.figures.axes import (
    TARGET_STYLE,
    colorline,
    column_lines,
    data_view,
    direction_arrows,
    figure_legend,
    headroom,
    limit_label,
    limit_lines,
    mark_incomplete,
    off_scale_note,
    omitted_note,
    plane_labels,
    pos_vel_axes,
    thrust_limits,
    time_series_axes,
    torque_limits,
)
from dynarm_cli.report.figures.context import CannotDrawError, DrawContext
from dynarm_cli.report.figures.margins import fixed_grid, legend_margin
from dynarm_cli.report.figures.style import INCOMPLETE_COLOR, PALETTE, colors, rotor_colors
from dynarm_cli.report.figures.views import (
    AXIS_NAMES,
    main_axis,
    relevant_columns,
    sample_index,
    skeleton_index,
    task_end,
    task_plane,
)
from dynarm_cli.report.select import LogInfo, PlannedFigure


def ee_error_panel(ax: Axes, log: LogData, idx: np.ndarray, pos: np.ndarray) -> None:
    """End-effector position error ``pos − p_target`` per axis and its norm [mm], the largest
    norm marked and written."""
    t = log.t[idx]
    diff = 1e3 * (pos - log.ee_pos_target)
    err = np.linalg.norm(diff, axis=1)
    for a, color in zip(range(3), (PALETTE[0], PALETTE[1], PALETTE[2]), strict=True):
        ax.plot(t, diff[idx, a], color=color, lw=0.9, label=f"{AXIS_NAMES[a]}")
    ax.plot(t, err[idx], color="0.1", lw=1.3, label="‖p − p_target‖")
    if not np.any(np.isfinite(err)):
        return
    k = int(np.nanargmax(err))
    ax.plot(log.t[k], err[k], "v", color="0.1", ms=4)
    lo, hi = float(log.t[0]), float(log.t[-1])
    right = log.t[k] > lo + 0.6 * (hi - lo)
    ax.annotate(
        f"max {err[k]:.2f} mm at {log.t[k]:.2f} s",
        xy=(log.t[k], err[k]),
        xytext=(-5 if right else 5, 2),
        textcoords="offset points",
        ha="right" if right else "left",
        va="bottom",
        fontsize=6.5,
    )
    headroom(ax, fraction=0.2)
    ax.legend(loc="upper left", ncol=4, fontsize=6.5)


def joint_error_panels(
    ax_q: Axes,
    ax_qd: Axes | None,
    log: LogData,
    idx: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray | None,
    joints: list[int],
    joint_colors: list[str],
) -> list[Line2D]:
    """Joint tracking errors ``q − q_des`` [mrad] (and ``q̇ − q̇_des`` [rad/s]) of ``joints``,
    each with its largest value in the legend; returns the handles of the angle panel."""
    t = log.t[idx]
    handles: list[Line2D] = []
    names = log.meta.joint_names
    for j, color in zip(joints, joint_colors, strict=True):
        e = 1e3 * (q[:, j] - log.q_des[:, j])
        peak = float(np.nanmax(np.abs(e))) if np.any(np.isfinite(e)) else math.nan
        handles.extend(
            ax_q.plot(t, e[idx], color=color, label=f"{names[j]} (max |e| {peak:.3g} mrad)")
        )
        if ax_qd is not None and qd is not None:
            ax_qd.plot(t, (qd[:, j] - log.qd_des[:, j])[idx], color=color)
    return handles


def draw_fig7(parent: FigureBase, planned: PlannedFigure, ctx: DrawContext) -> None:
    """Fig. 7: end-effector position and velocity against the target, the end-effector error
    per axis, and the joint tracking errors."""
    info = planned.logs[0]
    log = info.log
    idx = sample_index(log.n_steps)
    t = log.t[idx]
    axis = main_axis(log.ee_pos_target)
    name = AXIS_NAMES[axis]
    q = log.q_true if log.q_true is not None else log.q
    qd = log.qd_true if log.qd_true is not None else log.qd
    sk, dropped = relevant_columns([q - log.q_des], skeleton_index(log))
    # Fixed margins: the twin axes' labels between the columns, the joints' legend below.
    gs, row = fixed_grid(
        parent, [1.0, 1.0], 2, (0.55, 0.12, 0.23, legend_margin(len(sk), 3, bool(dropped))),
        1.07, [0.31],
    )  # fmt: skip
    ax_p = parent.add_subplot(gs[row[0], 0])
    ax_e = parent.add_subplot(gs[row[0], 1], sharex=ax_p)
    ax_q = parent.add_subplot(gs[row[1], 0], sharex=ax_p)
    ax_qd = parent.add_subplot(gs[row[1], 1], sharex=ax_p)
    for ax in (ax_p, ax_e):
        ax.tick_params(axis="x", labelbottom=False)
    twin = pos_vel_axes(
        ax_p,
        t,
        [(log.ee_pos_target[idx, axis], TARGET_STYLE), (log.ee_pos[idx, axis], "-")],
        [(log.ee_vel_target[idx, axis], TARGET_STYLE), (log.ee_vel[idx, axis], "-")],
        f"position {name} [m]",
        f"velocity v{name} [m/s]",
    )
    end = task_end(info)
    time_series_axes(
        ax_p, f"position {name} [m]", log, xlabel=False, title=f"(a) end effector, {name}",
        t_end=end,
    )  # fmt: skip
    headroom(ax_p, twin, fraction=0.25)
    ax_p.legend(
        handles=[
            Line2D([], [], color="0.35", lw=3.2, alpha=0.35, label="target"),
            Line2D([], [], color="0.2", lw=1.1, label="simulated"),
        ],
        loc="upper left",
        ncol=2,
        fontsize=6.5,
    )
    ee_error_panel(ax_e, log, idx, log.ee_pos)
    time_series_axes(
        ax_e, "error [mm]", log, xlabel=False, title="(b) end-effector error p − p_target",
        t_end=end,
    )  # fmt: skip
    handles = joint_error_panels(ax_q, ax_qd, log, idx, q, qd, sk, colors(len(sk)))
    time_series_axes(ax_q, "q − q_des [mrad]", log, title="(c) joint angle error", t_end=end)
    time_series_axes(ax_qd, "q̇ − q̇_des [rad/s]", log, title="(d) joint velocity error", t_end=end)
    note = omitted_note([log.meta.joint_names[j] for j in dropped], "|q − q_des|")
    figure_legend(parent, handles, ncol=3, title=note)


def draw_fig8(parent: FigureBase, planned: PlannedFigure, ctx: DrawContext) -> None:
    """Fig. 8: the reference end-effector path in 3D and in the task's plane, with direction."""
    from matplotlib.ticker import MaxNLocator
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    info = planned.logs[0]
    log = info.log
    idx = sample_index(log.n_steps)
    t = log.t[idx]
    ref = log.ee_pos_target[idx]
    cmap = matplotlib.colormaps["viridis"]
    norm = Normalize(float(t[0]), float(t[-1]) if t[-1] > t[0] else float(t[0]) + 1.0)
    plane = task_plane(info)
    gs = parent.add_gridspec(1, 2, width_ratios=[1.45, 1.0], wspace=0.12)
    ax3 = parent.add_subplot(gs[0, 0], projection="3d")
    segs = np.stack([ref[:-1], ref[1:]], axis=1)
    lc3 = Line3DCollection(list(segs), cmap=cmap, norm=norm, lw=1.6)
    lc3.set_array(0.5 * (t[:-1] + t[1:]))
    ax3.add_collection3d(lc3)
    marks = np.linspace(0, len(ref) - 2, 10).astype(int)[1:-1]
    d = ref[marks + 1] - ref[marks]
    dn = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
    size = float(np.max(np.ptp(ref, axis=0))) or 1.0
    ax3.quiver(*ref[marks].T, *(dn * 0.1 * size).T, color="0.15", lw=0.9)
    ax3.scatter(*ref[0], color="0.15", s=14)
    ax3.scatter([0.0], [0.0], [0.0], marker="s", color="k", s=16)  # robot base
    pts = np.vstack([ref, np.zeros((1, 3))])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    # To scale: one metre is as long on every axis (cubic data limits, then equal aspect).
    centre, half = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo))
    ax3.set_xlim(centre[0] - half, centre[0] + half)
    ax3.set_ylim(centre[1] - half, centre[1] + half)
    ax3.set_zlim(centre[2] - half, centre[2] + half)
    ax3.set_box_aspect((1.0, 1.0, 1.0), zoom=1.15)
    normal = ({0, 1, 2} - set(plane)).pop()
    ax3.view_init(elev=22, azim={0: -25, 1: -65, 2: -60}[normal])
    for axis in (ax3.xaxis, ax3.yaxis, ax3.zaxis):
        axis.set_major_locator(MaxNLocator(4))
    ax3.set_xlabel("x [m]", labelpad=-2)
    ax3.set_ylabel("y [m]", labelpad=-2)
    ax3.set_zlabel("z [m]", labelpad=-3)
    ax3.tick_params(labelsize=6.5, pad=0)
    ax3.set_title("(a) 3D (■ robot base)", loc="left")
    ax = parent.add_subplot(gs[0, 1])
    xy = ref[:, list(plane)]
    lc = colorline(ax, xy, t, cmap)
    direction_arrows(ax, xy)
    ax.plot(*xy[0], "o", color="0.15", ms=5, mfc="none", label="start")
    plane_labels(ax, plane)
    ax.set_title(f"(b) {AXIS_NAMES[plane[0]]}–{AXIS_NAMES[plane[1]]} plane", loc="left")
    ax.legend(loc="upper right")
    parent.colorbar(lc, ax=ax, label="time [s]", shrink=0.85, pad=0.02)


#: A one-step torque change larger than this share of the joint's torque range is marked.
JUMP_SHARE = 0.25


def torque_jump(log: LogData, joints: list[int]) -> tuple[int, int, float] | None:
    """The largest one-step change of applied torque |Δτ| [N·m] among the steps of ``joints``
    that change a joint's torque by more than :data:`JUMP_SHARE` of its range: (joint, step
    after the jump, |Δτ|), or ``None`` when there is no such step."""
    tau = log.tau_applied
    if tau is None or log.n_steps < 3 or not joints:
        return None
    d = np.abs(np.diff(tau[:, joints], axis=0))
    span = np.ptp(tau[:, joints], axis=0)
    share = np.divide(d, span, out=np.zeros_like(d), where=span > 0)
    big = np.where(share > JUMP_SHARE, d, 0.0)
    if not np.any(big > 0.0):
        return None
    k, c = np.unravel_index(int(np.argmax(big)), big.shape)
    return joints[int(c)], int(k) + 1, float(d[k, c])


def mark_torque_jump(ax: Axes, info: LogInfo, joints: list[int]) -> None:
    """Mark the largest one-step torque jump (:func:`torque_jump`) and say where it happens:
    at a jump of the target acceleration (for a figure-eight, where the two circles meet and
    the centripetal acceleration flips)."""
    log = info.log
    found = torque_jump(log, joints)
    if found is None or log.tau_applied is None:
        return
    j, k, jump = found
    dt_ms = 1e3 * float(log.t[k] - log.t[k - 1])
    text = f"{log.meta.joint_names[j]}: Δτ = {jump:.0f} N·m in one {dt_ms:.3g} ms step"
    text += f"\nat t = {log.t[k - 1]:.3f} s"
    acc = log.ee_acc_target
    lo, hi = max(k - 3, 1), min(k + 3, log.n_steps - 1)
    if np.all(np.isfinite(acc[lo - 1 : hi + 1])):
        steps = np.linalg.norm(np.diff(acc, axis=0), axis=1)
        near = float(np.max(steps[lo - 1 : hi]))
        typical = float(np.median(steps)) if steps.size else 0.0
        if near > 10.0 * max(typical, 1e-12):
            text += f", where the target acceleration jumps by {near:.1f} m/s²"
            if info.task_type == "figure_eight":
                text += "\n(the two circles meet: the centripetal acceleration flips)"
    y = float(log.tau_applied[k, j])
    ax.plot(log.t[k], y, "o", ms=7, mfc="none", mec=INCOMPLETE_COLOR, mew=1.0, zorder=7)
    x0, x1 = ax.get_xlim()
    right = log.t[k] > x0 + 0.5 * (x1 - x0)
    ax.annotate(
        text,
        xy=(log.t[k], y),
        xytext=(0.02 if not right else 0.98, 0.03),
        textcoords="axes fraction",
        ha="left" if not right else "right",
        va="bottom",
        fontsize=5.8,
        color=INCOMPLETE_COLOR,
        arrowprops={"arrowstyle": "-", "color": INCOMPLETE_COLOR, "lw": 0.6},
        bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.8, "pad": 0.5},
        zorder=8,
    )


def draw_fig9(parent: FigureBase, planned: PlannedFigure, ctx: DrawContext) -> None:
    """Fig. 9: path in the task plane, applied torque, joint velocity and applied thrust."""
    info = planned.logs[0]
    log = info.log
    if log.tau_applied is None or log.thrust_applied is None:
        raise CannotDrawError(f"log {info.source}: no applied joint torque or thrust channel")
    idx = sample_index(log.n_steps)
    t = log.t[idx]
    qd = log.qd_true if log.qd_true is not None else log.qd  # the simulator's, not the noisy one
    sk, dropped = relevant_columns([log.tau_applied, qd], skeleton_index(log))
    names = [log.meta.joint_names[j] for j in sk]
    j_colors = colors(len(sk))
    bottom = legend_margin(len(sk) + log.meta.nr, 5, bool(dropped))
    gs, row = fixed_grid(parent, [1.0, 1.0], 2, (0.6, 0.1, 0.23, bottom), 0.62, [0.64])
    (ax_p, ax_tau), (ax_v, ax_l) = [[parent.add_subplot(gs[r, c]) for c in (0, 1)] for r in row]
    plane = task_plane(info)
    a, b = plane
    err = 1e3 * float(np.max(np.linalg.norm(log.ee_pos - log.ee_pos_target, axis=1)))
    # the target as a pale band: the simulated path runs within millimetres of it
    ax_p.plot(log.ee_pos_target[idx, a], log.ee_pos_target[idx, b], color="0.35", lw=3.2,
              alpha=0.35, label="target")  # fmt: skip
    ax_p.plot(log.ee_pos[idx, a], log.ee_pos[idx, b], color=PALETTE[0], lw=0.9,
              label=f"actual (max error {err:.1f} mm)")  # fmt: skip
    ax_p.plot(log.ee_pos[0, a], log.ee_pos[0, b], "o", color=PALETTE[0], ms=4, mfc="none")
    plane_labels(ax_p, plane)
    ax_p.set_title(f"(a) end effector, {AXIS_NAMES[a]}–{AXIS_NAMES[b]} plane", loc="left")
    lo, hi = log.ee_pos_target[:, b].min(), log.ee_pos_target[:, b].max()
    ax_p.update_datalim([[float(log.ee_pos_target[0, a]), hi + 0.25 * (hi - lo)]])
    ax_p.autoscale_view()
    ax_p.legend(loc="upper center", ncol=2, fontsize=6.5)
    mark_incomplete(ax_p, log)
    handles = column_lines(ax_tau, t, log.tau_applied[idx][:, sk], names, j_colors)
    torque_limits(ax_tau, log, sk)
    time_series_axes(ax_tau, "τ [N·m]", log, title="(b) applied joint torque", t_end=task_end(info))
    mark_torque_jump(ax_tau, info, sk)
    v_lines = column_lines(ax_v, t, qd[idx][:, sk], names, j_colors)
    # The speed limits within 2.5 spans of the velocities are drawn, the others named.
    vmax = log.meta.velocity_max[sk]
    lo, hi = data_view(ax_v, v_lines, 2.5)
    inside = vmax[np.isfinite(vmax) & (vmax <= max(abs(lo), abs(hi)))]
    far = vmax[np.isfinite(vmax) & (vmax > max(abs(lo), abs(hi)))]
    limit_lines(ax_v, inside, limit_label("max", inside, "rad/s", True), symmetric=True)
    if far.size:
        off_scale_note(ax_v, [limit_label("max", far, "rad/s", True)])
    time_series_axes(ax_v, "q̇ [rad/s]", log, title="(c) joint velocity", t_end=task_end(info))
    r_handles = column_lines(
        ax_l, t, log.thrust_applied[idx], log.meta.rotor_names, rotor_colors(log.meta.nr)
    )
    thrust_limits(ax_l, log)
    time_series_axes(ax_l, "λ [N]", log, title="(d) applied thrust", t_end=task_end(info))
    note = omitted_note([log.meta.joint_names[j] for j in dropped], "|τ| and |q̇|")
    figure_legend(parent, handles + r_handles, ncol=5, title=note)
