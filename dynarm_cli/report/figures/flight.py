"""Flight figures (``base: floating`` logs): base and end effector, thrust vectors with gimbals
and joint torques, and the whole-body controller beside the multirotor baseline.

The arrays come from :func:`~dynarm_cli.report.flight_data.flight_view` (the log's flight
channels, read once per file). Few axes per figure and one layout pass (``layout.make_figure``);
time series are sampled to :data:`~dynarm_cli.report.figures.views.MAX_POINTS`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import cast

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure, FigureBase, SubFigure
from matplotlib.gridspec import GridSpec
from matplotlib.lines import Line2D

from dynarm_cli.log.records import LogData
from dynarm_cli.report.figures.axes import (
    TARGET_STYLE,
    data_view,
    headroom,
    limit_label,
    limit_lines,
    mark_incomplete,
    off_scale_note,
    pos_vel_axes,
    time_series_axes,
    torque_limits,
)
from dynarm_cli.report.figures.context import CannotDrawError, DrawContext
from dynarm_cli.report.figures.style import LIMIT_COLOR, PALETTE, colors, rotor_colors
from dynarm_cli.report.figures.tracking import ee_error_panel
from dynarm_cli.report.figures.views import (
    AXIS_NAMES,
    main_axis,
    relevant_columns,
    sample_index,
    skeleton_index,
    task_end,
)
from dynarm_cli.report.flight_data import FlightDataError, FlightView, flight_view
from dynarm_cli.report.flight_select import flight_controller
from dynarm_cli.report.select import LogInfo, PlannedFigure

__all__ = ["FLIGHT_DRAW", "draw_flight_actuators", "draw_flight_compare", "draw_flight_motion"]

#: Colours of the flight controllers in the comparison figure.
FLIGHT_CONTROLLER_COLORS = {"whole_body": "#0072B2", "multirotor": "#D55E00"}
#: Height [in] of one rotor row of the actuators figure, and of the rest of it.
ROTOR_ROW_HEIGHT, ACTUATORS_BASE_HEIGHT = 1.2, 2.0
#: Most points per line: a panel is about 450 px wide at 150 dpi, and the PDF writes every point
#: (fewer than the other figures' :data:`~dynarm_cli.report.figures.views.MAX_POINTS`).
FLIGHT_POINTS = 500
#: Line style of the measured twin of a true curve.
MEAS_STYLE = (0, (3.0, 1.5))


def _view(info: LogInfo) -> FlightView:
    try:
        return flight_view(info.log)
    except FlightDataError as exc:
        raise CannotDrawError(str(exc)) from None


def _grid(
    parent: FigureBase,
    nrows: int,
    ncols: int,
    margins: tuple[float, float, float, float],
    gaps: tuple[float, float],
    height_ratios: Sequence[float] | None = None,
) -> GridSpec:
    """A grid of panels at fixed margins (left, right, top, bottom) and gaps (between columns,
    between rows) in inches: the flight figures lay themselves out, so the figure needs no
    layout engine (its solver measures every tick label of every panel, most of the drawing
    time; :func:`~dynarm_cli.report.figures.layout.make_figure` then only rounds positions)."""
    fig = parent.figure
    if isinstance(fig, Figure) and fig.get_layout_engine() is not None:
        fig.set_layout_engine("none")
    assert isinstance(parent, (Figure, SubFigure))
    dpi = fig.dpi
    width, height = parent.bbox.width / dpi, parent.bbox.height / dpi
    left, right, top, bottom = margins
    wgap, hgap = gaps
    axis_w = max((width - left - right - (ncols - 1) * wgap) / ncols, 0.1)
    axis_h = max((height - top - bottom - (nrows - 1) * hgap) / nrows, 0.1)
    return parent.add_gridspec(
        nrows,
        ncols,
        left=left / width,
        right=1.0 - right / width,
        top=1.0 - top / height,
        bottom=bottom / height,
        wspace=wgap / axis_w,
        hspace=hgap / axis_h,
        height_ratios=height_ratios,
    )


def _pin_titles(parent: FigureBase) -> None:
    """Fix every panel's titles at the top of the panel (as matplotlib puts them when no tick
    labels are on top), instead of measuring the panel's tick labels at each save to place
    them: a third of the save time of these many-panel figures. (An explicit ``y`` of the
    centre title, empty here, turns the automatic placement off for all three titles.)"""
    for ax in cast("list[Axes]", parent.axes):
        ax.set_title("", loc="center", y=1.0)


def _legend_below(
    parent: FigureBase, handles: Sequence[Line2D], ncol: int, title: str | None
) -> None:
    """One legend centred at the bottom of the figure (in the margin :func:`_grid` left)."""
    parent.legend(
        handles=list(handles),
        loc="lower center",
        bbox_to_anchor=(0.5, 0.0),
        ncol=max(1, min(ncol, len(handles))),
        title=title,
        title_fontsize=6.5,
        fontsize=7,
        frameon=False,
        borderaxespad=0.2,
    )


def _legend_rows(count: int, ncol: int, title: bool) -> int:
    return math.ceil(count / ncol) + (1 if title else 0)


def _error_lines(
    ax: Axes,
    t: np.ndarray,
    idx: np.ndarray,
    err: np.ndarray,
    meas: np.ndarray | None,
    unit: str,
    scale: float,
) -> None:
    """Per-axis components, the norm (black, its maximum written) and the measured norm."""
    for a in range(3):
        ax.plot(t, scale * err[idx, a], color=PALETTE[a], lw=0.9, label=AXIS_NAMES[a])
    norm = scale * np.linalg.norm(err, axis=1)
    peak = float(np.max(norm)) if norm.size else math.nan
    ax.plot(t, norm[idx], color="0.1", lw=1.3, label=f"‖·‖ max {peak:.3g} {unit}")
    if meas is not None:
        m = scale * np.linalg.norm(meas, axis=1)
        same = bool(np.allclose(m, norm, rtol=0.0, atol=1e-9 * max(peak, 1e-12)))
        ax.plot(
            t,
            m[idx],
            color="0.45",
            lw=1.0,
            ls=MEAS_STYLE,
            label="measured" + (" = true" if same else f" max {float(np.max(m)):.3g}"),
        )
    headroom(ax, fraction=0.35)
    ax.legend(loc="upper left", ncol=3, fontsize=6.2)


def draw_flight_motion(parent: FigureBase, planned: PlannedFigure, ctx: DrawContext) -> None:
    """Base position and attitude error, end-effector position and error."""
    info = planned.logs[0]
    log = info.log
    view = _view(info)
    idx = sample_index(log.n_steps, FLIGHT_POINTS)
    t = log.t[idx]
    end = task_end(info)
    gs = _grid(parent, 2, 2, (0.8, 0.3, 0.25, 0.45), (1.3, 0.4))
    (ax_p, ax_r), (ax_e, ax_d) = cast(np.ndarray, gs.subplots(sharex=True))
    _error_lines(ax_p, t, idx, view.base_pos_error, view.base_pos_error_meas, "mm", 1e3)
    time_series_axes(
        ax_p, "error [mm]", log, xlabel=False, title="(a) base position p − p_target", t_end=end
    )
    _error_lines(ax_r, t, idx, view.base_rot_error, view.base_rot_error_meas, "°", 180 / math.pi)
    time_series_axes(
        ax_r, "error [deg]", log, xlabel=False, title="(b) base attitude error", t_end=end
    )
    axis = main_axis(log.ee_pos_target)
    name = AXIS_NAMES[axis]
    twin = pos_vel_axes(
        ax_e,
        t,
        [(log.ee_pos_target[idx, axis], TARGET_STYLE), (log.ee_pos[idx, axis], "-")],
        [(log.ee_vel_target[idx, axis], TARGET_STYLE), (log.ee_vel[idx, axis], "-")],
        f"position {name} [m]",
        f"velocity v{name} [m/s]",
    )
    time_series_axes(
        ax_e, f"position {name} [m]", log, title=f"(c) end effector, {name}", t_end=end
    )
    headroom(ax_e, twin, fraction=0.3)
    actual = "planned" if log.meta.kind == "plan" else "simulated"
    ax_e.legend(
        handles=[
            Line2D([], [], color="0.35", lw=3.2, alpha=0.35, label="target"),
            Line2D([], [], color="0.2", lw=1.1, label=actual),
        ],
        loc="upper left",
        ncol=2,
        fontsize=6.5,
    )
    ee_error_panel(ax_d, log, idx, log.ee_pos)
    time_series_axes(
        ax_d, "error [mm]", log, title="(d) end-effector error p − p_target", t_end=end
    )
    _pin_titles(parent)


def _thrust_panel(ax: Axes, log: LogData, view: FlightView, i: int, idx: np.ndarray) -> None:
    """Rotor ``i``: world components of f and ‖f‖ against its λ_max."""
    t = log.t[idx]
    f = view.thrust_vec[idx, i, :]
    mag = np.linalg.norm(view.thrust_vec[:, i, :], axis=1)
    # the magnitude as a pale band under the components (f_z runs close to it in a hover)
    ax.plot(t, mag[idx], color="0.2", lw=3.4, alpha=0.3, solid_capstyle="butt", label="‖f‖")
    for a in range(3):
        ax.plot(t, f[:, a], color=PALETTE[a], lw=0.9, label=f"f_{AXIS_NAMES[a]}")
    lam_max = float(log.meta.thrust_max[i])
    limit_lines(ax, [lam_max], f"λ_max {lam_max:g} N")
    lam_min = float(log.meta.thrust_min[i])
    if math.isfinite(lam_min) and lam_min != 0.0:
        limit_lines(ax, [lam_min], f"λ_min {lam_min:g} N")
    peak = float(np.max(mag)) if mag.size else math.nan
    ax.set_title(
        f"{log.meta.rotor_names[i]}: peak ‖f‖ {peak:.3g} N = {peak / lam_max:.2f} λ_max",
        loc="left",
        fontsize=7.5,
    )
    ax.set_ylabel("f [N]")


def _gimbal_panel(ax: Axes, log: LogData, view: FlightView, i: int, idx: np.ndarray) -> None:
    """Rotor ``i``'s gimbal angles (solid) against their commands (dashed)."""
    cols = view.gimbals[i] if i < len(view.gimbals) else ()
    if not cols:
        ax.text(0.5, 0.5, "fixed rotor (no gimbal)", ha="center", va="center",
                transform=ax.transAxes, fontsize=7, color=LIMIT_COLOR)  # fmt: skip
        ax.set_yticks([])
        return
    t = log.t[idx]
    q = log.q_true if log.q_true is not None else log.q
    names = log.meta.joint_names
    for j, color in zip(cols, colors(len(cols), (PALETTE[3], PALETTE[4], PALETTE[5])), strict=True):
        lag = float(np.max(np.abs(q[:, j] - log.q_des[:, j])))
        ax.plot(t, q[idx, j], color=color, lw=1.1, label=f"{names[j]} (lag ≤ {lag:.2g})")
        ax.plot(t, log.q_des[idx, j], color=color, lw=0.9, ls=MEAS_STYLE)
    ax.set_ylabel("angle [rad]")
    ax.set_title("gimbal angle (solid), command (dashed)", loc="left", fontsize=7.0)
    headroom(ax, fraction=0.5)
    ax.legend(loc="upper left", ncol=min(len(cols), 2), fontsize=5.8)


def draw_flight_actuators(parent: FigureBase, planned: PlannedFigure, ctx: DrawContext) -> None:
    """One row per rotor (thrust vector | gimbal angles), then the skeleton joint torques."""
    info = planned.logs[0]
    log = info.log
    view = _view(info)
    nr = log.meta.nr
    idx = sample_index(log.n_steps, FLIGHT_POINTS)
    end = task_end(info)
    tau = log.tau_applied if log.tau_applied is not None else log.tau
    sk, dropped = relevant_columns([tau], skeleton_index(log))
    rows = _legend_rows(len(sk), 6, bool(dropped))
    gs = _grid(
        parent,
        nr + 1,
        2,
        (0.7, 0.3, 0.22, 0.5 + 0.17 * rows),
        (0.75, 0.3),
        height_ratios=[1.0] * nr + [1.5],
    )
    first: Axes | None = None
    for i in range(nr):
        ax_f = parent.add_subplot(gs[i, 0], sharex=first)
        first = first or ax_f
        ax_g = parent.add_subplot(gs[i, 1], sharex=first)
        _thrust_panel(ax_f, log, view, i, idx)
        _gimbal_panel(ax_g, log, view, i, idx)
        for ax in (ax_f, ax_g):
            time_series_axes(ax, ax.get_ylabel(), log, xlabel=False, t_end=end)
            ax.tick_params(labelbottom=False)
        if i == 0:
            headroom(ax_f, fraction=0.35)
            ax_f.legend(loc="upper left", ncol=4, fontsize=6.0)
    ax_t = parent.add_subplot(gs[nr, :], sharex=first)
    t = log.t[idx]
    lines: list[Line2D] = []
    for j, color in zip(sk, colors(len(sk)), strict=True):
        lines.extend(ax_t.plot(t, tau[idx, j], color=color, label=log.meta.joint_names[j]))
    off = torque_limits(ax_t, log, sk, view=data_view(ax_t, lines))
    off_scale_note(ax_t, off)
    what = "applied" if log.tau_applied is not None else "planned"
    time_series_axes(ax_t, "τ [N·m]", log, title=f"skeleton joint torque ({what})", t_end=end)
    note = None
    if dropped:
        note = "not shown (|τ| < 1 % of the largest): " + ", ".join(
            log.meta.joint_names[j] for j in dropped
        )
    _legend_below(parent, lines, 6, note)
    _pin_titles(parent)


def _compare_row(
    axes: Sequence[Axes],
    infos: Sequence[LogInfo],
    values: Callable[[LogInfo], np.ndarray],
    ylabel: str,
    title: str,
    unit: str,
) -> None:
    """One quantity per controller, side by side, the row on one scale."""
    for ax, info in zip(axes, infos, strict=True):
        log = info.log
        idx = sample_index(log.n_steps, FLIGHT_POINTS)
        v = values(info)
        color = FLIGHT_CONTROLLER_COLORS.get(flight_controller(info), PALETTE[6])
        peak = float(np.max(v)) if v.size else math.nan
        ax.plot(log.t[idx], v[idx], color=color, lw=1.2, label=f"max {peak:.3g} {unit}")
        ax.legend(loc="upper left", fontsize=6.5)
        time_series_axes(ax, ylabel, log, xlabel=False, title=title, t_end=task_end(info))
    lo = min(ax.get_ylim()[0] for ax in axes)
    hi = max(ax.get_ylim()[1] for ax in axes)
    for ax in axes:
        ax.set_ylim(min(lo, 0.0), hi + 0.25 * (hi - min(lo, 0.0)))


def draw_flight_compare(parent: FigureBase, planned: PlannedFigure, ctx: DrawContext) -> None:
    """The flight controllers side by side: ee error, base position and attitude error, thrust."""
    infos = planned.logs
    views = {id(i): _view(i) for i in infos}
    rows = _legend_rows(max(i.log.meta.nr for i in infos), 6, False)
    gs = _grid(parent, 4, len(infos), (0.7, 0.3, 0.45, 0.5 + 0.17 * rows), (0.8, 0.42))
    axes = gs.subplots(sharex=True, squeeze=False)
    for col, info in enumerate(infos):
        name = flight_controller(info)
        axes[0, col].annotate(
            f"{name} (#{info.index})", xy=(0.5, 1.28), xycoords="axes fraction", ha="center",
            fontsize=8.5, fontweight="bold",
            color=FLIGHT_CONTROLLER_COLORS.get(name, PALETTE[6]),
        )  # fmt: skip
    _compare_row(
        axes[0],
        infos,
        lambda i: 1e3 * np.linalg.norm(i.log.ee_pos - i.log.ee_pos_target, axis=1),
        "‖p − p_target‖ [mm]",
        "(a) end-effector error",
        "mm",
    )
    _compare_row(
        axes[1],
        infos,
        lambda i: 1e3 * np.linalg.norm(views[id(i)].base_pos_error, axis=1),
        "‖p_base − p_target‖ [mm]",
        "(b) base position error",
        "mm",
    )
    _compare_row(
        axes[2],
        infos,
        lambda i: np.degrees(np.linalg.norm(views[id(i)].base_rot_error, axis=1)),
        "angle [deg]",
        "(c) base attitude error",
        "°",
    )
    handles: list[Line2D] = []
    for col, info in enumerate(infos):
        ax = axes[3, col]
        log = info.log
        idx = sample_index(log.n_steps, FLIGHT_POINTS)
        mags = np.linalg.norm(views[id(info)].thrust_vec, axis=2)
        lines = [
            ax.plot(log.t[idx], mags[idx, r], color=c, lw=1.0, label=n)[0]
            for r, (n, c) in enumerate(
                zip(log.meta.rotor_names, rotor_colors(log.meta.nr), strict=True)
            )
        ]
        handles = handles or lines
        lam = log.meta.thrust_max
        limit_lines(ax, lam, limit_label("λ max", lam, "N"))
        time_series_axes(ax, "‖f‖ [N]", log, title="(d) thrust magnitude", t_end=task_end(info))
        mark_incomplete(ax, log)
    top = max(ax.get_ylim()[1] for ax in axes[3])
    for ax in axes[3]:
        ax.set_ylim(0.0, top)
    _legend_below(parent, handles, 6, None)
    _pin_titles(parent)


#: Drawing function of each flight figure kind.
FLIGHT_DRAW: dict[str, Callable[[FigureBase, PlannedFigure, DrawContext], None]] = {
    "flight-motion": draw_flight_motion,
    "flight-actuators": draw_flight_actuators,
    "flight-compare": draw_flight_compare,
}


def flight_figure_size(planned: PlannedFigure, width: float) -> tuple[float, float]:
    """Width and height [in] of a flight figure (without caption)."""
    if planned.kind == "flight-actuators":
        nr = planned.logs[0].log.meta.nr
        return width, ACTUATORS_BASE_HEIGHT + ROTOR_ROW_HEIGHT * nr
    if planned.kind == "flight-compare":
        return width, 6.4
    return width, 5.0
