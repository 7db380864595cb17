"""Figures of a recorded robot run (a bag): tracking, actuators against their limits, the ID
consistency check, the ID solve times and the bag's topic timing (``Fig. R1`` … ``Fig. R5``).

Everything is labelled "measured" or "logged", never "simulated": the data are the robot's.
The bag-only data (topic times, raw solve times, the ID check) come from
:class:`~dynarm_cli.report.recorded.RecordedRun` in the drawing context.
"""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import FigureBase
from matplotlib.lines import Line2D

from dynarm_cli.report.figures.axes import (
    TARGET_STYLE,
    column_lines,
    data_view,
    figure_legend,
    headroom,
    limit_lines,
    off_scale_note,
    omitted_note,
    plane_labels,
    pos_vel_axes,
    thrust_limits,
    time_series_axes,
    torque_limits,
)
from dynarm_cli.report.figures.context import CannotDrawError, DrawContext
from dynarm_cli.report.figures.style import (
    INCOMPLETE_COLOR,
    LIMIT_COLOR,
    PALETTE,
    colors,
    rotor_colors,
)
from dynarm_cli.report.figures.tracking import ee_error_panel, joint_error_panels
from dynarm_cli.report.figures.views import (
    AXIS_NAMES,
    main_axis,
    relevant_columns,
    sample_index,
    skeleton_index,
    view_plane,
)
from dynarm_cli.report.recorded import GAP_PERIODS, RecordedRun
from dynarm_cli.report.select import PlannedFigure

#: A target path whose ends are closer than this share of its largest range is closed.
CLOSED_SHARE = 0.1


#: The ID check figure shows differences to this share of the check's tolerance.
RESOLUTION = 1e-4


def _below(value: float | None, resolution: float) -> str:
    """``value`` to 3 digits, or ``"< resolution"`` when it is smaller."""
    if value is None or not np.isfinite(value):
        return "–"
    return f"< {resolution:.0e}" if abs(value) < resolution else f"{value:.3g}"


def is_closed_path(points: np.ndarray) -> bool:
    """Whether ``points`` ``(N, 3)`` trace a closed planar path (a circle, a figure-eight), not
    a point-to-point motion: two comparable ranges and ends that meet."""
    ok = points[np.all(np.isfinite(points), axis=1)]
    if len(ok) < 3:
        return False
    spread = np.sort(np.ptp(ok, axis=0))[::-1]
    if spread[0] <= 0 or spread[1] < 0.25 * spread[0]:
        return False
    return bool(np.linalg.norm(ok[-1] - ok[0]) < CLOSED_SHARE * spread[0])


def _no_data(ax: Axes, text: str) -> None:
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", fontsize=7,
            color=INCOMPLETE_COLOR, wrap=True)  # fmt: skip


def _recorded(ctx: DrawContext, planned: PlannedFigure) -> RecordedRun:
    run = ctx.recorded.get(id(planned.logs[0].log))
    if run is None:
        raise CannotDrawError(f"log {planned.logs[0].source}: not a recorded robot run")
    return run


def draw_robot_tracking(parent: FigureBase, planned: PlannedFigure, ctx: DrawContext) -> None:
    """Fig. R1: end effector (path or time series by the task's shape), its error per axis,
    and the joint angle and velocity errors of the measured joints against the commands."""
    info = planned.logs[0]
    log = info.log
    idx = sample_index(log.n_steps)
    t = log.t[idx]
    (ax_p, ax_e), (ax_q, ax_qd) = parent.subplots(2, 2)
    target = log.ee_pos_target
    if not np.any(np.isfinite(target)):
        _no_data(ax_p, "no end-effector target in the bag")
    elif is_closed_path(target):
        a, b = view_plane(target[np.all(np.isfinite(target), axis=1)])
        ax_p.plot(target[idx, a], target[idx, b], color="0.35", lw=3.2, alpha=0.35, label="target")
        ax_p.plot(log.ee_pos[idx, a], log.ee_pos[idx, b], color=PALETTE[0], lw=0.9,
                  label="measured")  # fmt: skip
        plane_labels(ax_p, (a, b))
        ax_p.set_title(f"(a) end effector, {AXIS_NAMES[a]}–{AXIS_NAMES[b]} plane", loc="left")
        ax_p.legend(loc="upper center", ncol=2, fontsize=6.5)
    else:
        axis = main_axis(target[np.all(np.isfinite(target), axis=1)])
        name = AXIS_NAMES[axis]
        twin = pos_vel_axes(
            ax_p,
            t,
            [(target[idx, axis], TARGET_STYLE), (log.ee_pos[idx, axis], "-")],
            [(log.ee_vel_target[idx, axis], TARGET_STYLE), (log.ee_vel[idx, axis], "-")],
            f"position {name} [m]",
            f"velocity v{name} [m/s]",
        )
        time_series_axes(ax_p, f"position {name} [m]", log, title=f"(a) end effector, {name}")
        headroom(ax_p, twin, fraction=0.25)
        ax_p.legend(
            handles=[
                Line2D([], [], color="0.35", lw=3.2, alpha=0.35, label="target"),
                Line2D([], [], color="0.2", lw=1.1, label="measured"),
            ],
            loc="upper left",
            ncol=2,
            fontsize=6.5,
        )
    ee_error_panel(ax_e, log, idx, log.ee_pos)
    time_series_axes(ax_e, "error [mm]", log, title="(b) end-effector error p − p_target")
    handles: list[Line2D] = []
    note = None
    if log.q_meas is None:
        for ax in (ax_q, ax_qd):
            _no_data(ax, "no measured joint state (joint_states) in the bag")
    else:
        q_err = log.q_meas - log.q_des
        sk, dropped = relevant_columns([np.nan_to_num(q_err)], skeleton_index(log))
        handles = joint_error_panels(
            ax_q, ax_qd, log, idx, log.q_meas, log.qd_meas, sk, colors(len(sk))
        )
        note = omitted_note([log.meta.joint_names[j] for j in dropped], "|q − q_des|")
    time_series_axes(ax_q, "q_meas − q_des [mrad]", log, title="(c) joint angle error")
    time_series_axes(ax_qd, "q̇_meas − q̇_des [rad/s]", log, title="(d) joint velocity error")
    if handles:
        figure_legend(parent, handles, ncol=3, title=note)


def draw_robot_actuators(parent: FigureBase, planned: PlannedFigure, ctx: DrawContext) -> None:
    """Fig. R2: measured joint torque (and the ID's) and the thrust command (and request)
    against the limits."""
    info = planned.logs[0]
    log = info.log
    idx = sample_index(log.n_steps)
    t = log.t[idx]
    ax_tau, ax_l = parent.subplots(1, 2)
    measured = log.tau_applied
    arrays = [a for a in (measured, log.tau) if a is not None]
    sk, dropped = relevant_columns([np.nan_to_num(a) for a in arrays], skeleton_index(log))
    names = [log.meta.joint_names[j] for j in sk]
    j_colors = colors(len(sk))
    handles: list[Line2D] = []
    if measured is not None and np.any(np.isfinite(measured[:, sk])):
        handles = column_lines(ax_tau, t, measured[idx][:, sk], names, j_colors)
        column_lines(ax_tau, t, log.tau[idx][:, sk], names, j_colors, ls="--", lw=0.7)
        title = "(a) joint torque: measured (solid), ID (dashed)"
    else:
        handles = column_lines(ax_tau, t, log.tau[idx][:, sk], names, j_colors)
        title = "(a) joint torque of the ID (no measured effort)"
    off = torque_limits(ax_tau, log, sk, view=data_view(ax_tau, handles))
    off_scale_note(ax_tau, off)
    time_series_axes(ax_tau, "τ [N·m]", log, title=title)
    r_colors = rotor_colors(log.meta.nr)
    applied = log.thrust_applied if log.thrust_applied is not None else log.thrust
    r_handles = column_lines(ax_l, t, applied[idx], log.meta.rotor_names, r_colors)
    if log.thrust_cmd is not None:
        column_lines(ax_l, t, log.thrust_cmd[idx], log.meta.rotor_names, r_colors, ls=":", lw=0.9)
    thrust_limits(ax_l, log)
    time_series_axes(ax_l, "λ [N]", log, title="(b) thrust: command (solid), request (dotted)")
    note = omitted_note([log.meta.joint_names[j] for j in dropped], "|τ|")
    figure_legend(parent, handles + r_handles, ncol=5, title=note)


def draw_robot_id_check(parent: FigureBase, planned: PlannedFigure, ctx: DrawContext) -> None:
    """Fig. R3: logged minus recomputed τ and λ at the checked steps, with the tolerances."""
    info = planned.logs[0]
    log = info.log
    run = _recorded(ctx, planned)
    check, steps = run.id_check, run.id_steps
    if check is None or steps is None:
        raise CannotDrawError(f"log {info.source}: no ID consistency check ({run.id_problem})")
    ax_tau, ax_l = parent.subplots(1, 2)
    sk = skeleton_index(log)
    names = [log.meta.joint_names[j] for j in sk]
    tol = check.tolerance
    q_tau = RESOLUTION * (tol.tau if tol is not None else 0.01)
    q_lam = RESOLUTION * (tol.thrust if tol is not None else 0.01)
    # Shown to 1e-4 of the tolerance: differences at rounding level (1e-9 N·m for a dynarm run)
    # are 0, so the figure does not depend on the last bits of the QP's arithmetic.
    tau_diff = np.round(steps.tau_diff[:, sk] / q_tau) * q_tau
    lam_diff = np.round(steps.thrust_diff / q_lam) * q_lam
    handles = column_lines(ax_tau, steps.t, tau_diff, names, colors(len(sk)))
    r_handles = column_lines(
        ax_l, steps.t, lam_diff, log.meta.rotor_names, rotor_colors(log.meta.nr)
    )
    if tol is not None:
        limit_lines(ax_tau, [tol.tau], f"tolerance ±{tol.tau:g} N·m", symmetric=True)
        limit_lines(ax_l, [tol.thrust], f"tolerance ±{tol.thrust:g} N", symmetric=True)
    time_series_axes(ax_tau, "τ_logged − τ_ID [N·m]", log, title="(a) joint torque")
    time_series_axes(ax_l, "λ_logged − λ_ID [N]", log, title="(b) thrust")
    s = check.settings
    verdict = "consistent" if check.consistent else "NOT consistent"
    lines = [
        f"{verdict}: max |Δτ| {_below(check.tau_diff_max, q_tau)} N·m, "
        f"max |Δλ| {_below(check.thrust_diff_max, q_lam)} N",
        f"{check.steps_checked} of {check.steps_total} steps",
    ]
    if s is not None:
        lines.append(
            f"ID: case {s.case or '–'}, {s.torque_limits} limits, {s.solver}, {s.form} form"
        )
    ax_tau.text(0.02, 0.03, "\n".join(lines), transform=ax_tau.transAxes, fontsize=6.2,
                va="bottom", color="0.15" if check.consistent else INCOMPLETE_COLOR,
                bbox={"facecolor": "white", "edgecolor": "0.8", "alpha": 0.85, "pad": 2.0},
                zorder=8)  # fmt: skip
    figure_legend(parent, handles + r_handles, ncol=5)


def draw_robot_solve_time(parent: FigureBase, planned: PlannedFigure, ctx: DrawContext) -> None:
    """Fig. R4: the raw ID solve times, distribution and over time."""
    info = planned.logs[0]
    run = _recorded(ctx, planned)
    us = run.solve_time_us
    if us.size == 0:
        raise CannotDrawError(f"log {info.source}: no ID solve time in the bag")
    ax_h, ax_t = parent.subplots(1, 2, width_ratios=[1.0, 1.4])
    # Log-spaced bins on a log axis: a few slow solves (the first, cold one) stay visible
    # without squeezing the bulk into one bar.
    positive = us[us > 0]
    lo, hi = (float(positive.min()), float(positive.max())) if positive.size else (1.0, 10.0)
    bins = np.geomspace(lo, hi * 1.0001 if hi > lo else lo * 10.0, 40)
    ax_h.hist(positive, bins=bins, color=PALETTE[0], alpha=0.85)
    ax_h.set_xscale("log")
    med, p95 = float(np.median(us)), float(np.percentile(us, 95.0))
    for k, (value, name) in enumerate(((med, "median"), (p95, "p95"))):
        ax_h.axvline(value, color=LIMIT_COLOR, ls="--", lw=0.8)
        ax_h.annotate(f"{name} {value:.3g} µs", xy=(value, 0.97 - 0.09 * k),
                      xycoords=("data", "axes fraction"), xytext=(3, 0),
                      textcoords="offset points", fontsize=6.5, va="top", color=LIMIT_COLOR,
                      bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.8, "pad": 0.4})  # fmt: skip
    ax_h.set_xlabel("solve time [µs] (log)")
    ax_h.set_ylabel("samples")
    ax_h.set_title(f"(a) distribution ({us.size} solves, max {us.max():.3g} µs)", loc="left")
    ax_t.plot(run.solve_t, us, ".", ms=2.0, color=PALETTE[0])
    ax_t.set_yscale("log")
    time_series_axes(ax_t, "solve time [µs] (log)", info.log, title="(b) over time")


def draw_robot_topics(parent: FigureBase, planned: PlannedFigure, ctx: DrawContext) -> None:
    """Fig. R5: each topic's rate over time and its gaps (dropouts)."""
    info = planned.logs[0]
    log = info.log
    run = _recorded(ctx, planned)
    topics = [tp for tp in run.topics if tp.t.size >= 2]
    if not topics:
        raise CannotDrawError(f"log {info.source}: no topic with two or more messages")
    ax_r, ax_g = parent.subplots(2, 1, sharex=True, height_ratios=[1.0, 1.6])
    line_colors = colors(len(topics))
    for k, (tp, color) in enumerate(zip(topics, line_colors, strict=True)):
        ax_r.plot(tp.t[1:], np.diff(tp.t) / tp.period, color=color, lw=0.8)
        starts, lengths = tp.gaps()
        if starts.size:
            ax_g.scatter(starts, np.full(starts.size, k), s=8 + 40 * lengths / lengths.max(),
                         color=INCOMPLETE_COLOR, marker="|", zorder=4)  # fmt: skip
        ax_g.hlines(k, tp.t[0], tp.t[-1], color=color, lw=2.0, alpha=0.5)
        ax_g.annotate(
            f"{tp.rate_hz:.1f} Hz, {starts.size} gap{'s' if starts.size != 1 else ''}",
            xy=(1.0, k), xycoords=("axes fraction", "data"), xytext=(3, 0),
            textcoords="offset points", va="center", fontsize=5.8,
        )  # fmt: skip
    time_series_axes(ax_r, "interval [periods]", log, xlabel=False,
                     title="(a) interval to the previous message, in median periods")  # fmt: skip
    limit_lines(ax_r, [GAP_PERIODS], f"gap > {GAP_PERIODS:g} periods")
    ax_r.set_ylim(bottom=0.0)
    ax_g.set_yticks(range(len(topics)), [tp.topic for tp in topics], fontsize=5.5)
    ax_g.set_ylim(len(topics) - 0.5, -0.5)
    ax_g.grid(axis="y", visible=False)
    time_series_axes(ax_g, "", log,
                     title=f"(b) coverage and gaps (| : interval > {GAP_PERIODS:g} periods)")  # fmt: skip
