"""Fig. 7–9: the simulated tracking, the reference path and the applied torque and thrust."""

from __future__ import annotations

import matplotlib
import numpy as np
from matplotlib.colors import Normalize
from matplotlib.figure import FigureBase

from dynarm_cli.report.figures.axes import (
    colorline,
    column_lines,
    direction_arrows,
    figure_legend,
    headroom,
    limit_label,
    limit_lines,
    mark_incomplete,
    omitted_note,
    plane_labels,
    thrust_limits,
    time_series_axes,
    torque_limits,
)
from dynarm_cli.report.figures.context import CannotDrawError, DrawContext
from dynarm_cli.report.figures.style import PALETTE, colors, rotor_colors
from dynarm_cli.report.figures.views import (
    AXIS_NAMES,
    main_axis,
    relevant_columns,
    sample_index,
    skeleton_index,
    task_end,
    task_plane,
)
from dynarm_cli.report.select import PlannedFigure


def draw_fig7(parent: FigureBase, planned: PlannedFigure, ctx: DrawContext) -> None:
    """Fig. 7: simulated end-effector position, velocity (vs target) and error norm."""
    info = planned.logs[0]
    log = info.log
    idx = sample_index(log.n_steps)
    t = log.t[idx]
    axis = main_axis(log.ee_pos_target)
    name = AXIS_NAMES[axis]
    ax_p, ax_v, ax_e = parent.subplots(3, 1, sharex=True)
    ax_p.plot(t, log.ee_pos_target[idx, axis], "--", color="0.2", label="target")
    ax_p.plot(t, log.ee_pos[idx, axis], color=PALETTE[0], label="simulated")
    ax_v.plot(t, log.ee_vel_target[idx, axis], "--", color="0.2", label="target")
    ax_v.plot(t, log.ee_vel[idx, axis], color=PALETTE[1], label="simulated")
    err = 1e3 * np.linalg.norm(log.ee_pos - log.ee_pos_target, axis=1)
    ax_e.plot(t, err[idx], color=PALETTE[2], label="‖p − p_target‖")
    k = int(np.argmax(err))
    ax_e.plot(log.t[k], err[k], "v", color=PALETTE[2], ms=4)
    end = task_end(info)
    time_series_axes(
        ax_p, f"{name} [m]", log, xlabel=False, title=f"(a) end-effector {name}", t_end=end
    )
    time_series_axes(
        ax_v, f"v{name} [m/s]", log, xlabel=False, title=f"(b) velocity v{name}", t_end=end
    )
    time_series_axes(ax_e, "error [mm]", log, title="(c) position error norm", t_end=end)
    lo, hi = ax_e.get_xlim()
    right = log.t[k] > lo + 0.6 * (hi - lo)
    ax_e.annotate(
        f"max {err[k]:.2f} mm at {log.t[k]:.2f} s",
        xy=(log.t[k], err[k]),
        xytext=(-5 if right else 5, -3),
        textcoords="offset points",
        ha="right" if right else "left",
        fontsize=6.5,
        va="top",
    )
    ax_e.set_ylim(bottom=0.0)
    headroom(ax_e, fraction=0.15)
    for ax in (ax_p, ax_v, ax_e):
        ax.legend(loc="best")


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
    gs = parent.add_gridspec(1, 2, width_ratios=[1.1, 1.0], wspace=0.15)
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
    ax3.set_xlim(lo[0], hi[0])
    ax3.set_ylim(lo[1], hi[1])
    ax3.set_zlim(lo[2], hi[2])
    ax3.set_box_aspect(tuple(np.maximum(hi - lo, 0.05 * float(np.max(hi - lo)))))
    normal = ({0, 1, 2} - set(plane)).pop()
    ax3.view_init(elev=22, azim={0: -25, 1: -65, 2: -60}[normal])
    for axis in (ax3.xaxis, ax3.yaxis, ax3.zaxis):
        axis.set_major_locator(MaxNLocator(4))
    ax3.set_xlabel("x [m]", labelpad=-2)
    ax3.set_ylabel("y [m]", labelpad=-2)
    ax3.set_zlabel("z [m]", labelpad=-4)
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
    (ax_p, ax_tau), (ax_v, ax_l) = parent.subplots(2, 2)
    plane = task_plane(info)
    a, b = plane
    err = 1e3 * float(np.max(np.linalg.norm(log.ee_pos - log.ee_pos_target, axis=1)))
    ax_p.plot(log.ee_pos_target[idx, a], log.ee_pos_target[idx, b], "--", color="0.2",
              label="target")  # fmt: skip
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
    column_lines(ax_v, t, qd[idx][:, sk], names, j_colors)
    vmax = log.meta.velocity_max[sk]
    peak_qd = float(np.max(np.abs(qd[:, sk]))) if sk else 0.0
    near = vmax[np.isfinite(vmax) & (peak_qd > 0.5 * vmax)]
    if near.size:
        limit_lines(ax_v, near, limit_label("max", near, "rad/s", True), symmetric=True)
    time_series_axes(ax_v, "q̇ [rad/s]", log, title="(c) joint velocity", t_end=task_end(info))
    r_handles = column_lines(
        ax_l, t, log.thrust_applied[idx], log.meta.rotor_names, rotor_colors(log.meta.nr)
    )
    thrust_limits(ax_l, log)
    time_series_axes(ax_l, "λ [N]", log, title="(d) applied thrust", t_end=task_end(info))
    note = omitted_note([log.meta.joint_names[j] for j in dropped], "|τ| and |q̇|")
    figure_legend(parent, handles + r_handles, ncol=5, title=note)
