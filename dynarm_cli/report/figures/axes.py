"""Shared panel helpers: time-series axes, limit lines, legends, coloured paths."""

from __future__ import annotations

import math
import textwrap
from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.colors import Colormap, Normalize
from matplotlib.figure import FigureBase
from matplotlib.lines import Line2D

from dynarm_cli.log.records import LogData
from dynarm_cli.report.figures.style import INCOMPLETE_COLOR, LIMIT_COLOR, PALETTE
from dynarm_cli.report.figures.views import AXIS_NAMES


def time_series_axes(
    ax: Axes,
    ylabel: str,
    log: LogData,
    *,
    xlabel: bool = True,
    title: str | None = None,
    t_end: float | None = None,
) -> None:
    """Label a time-series axis (time [s] on x), fit x to the log and mark an incomplete log.

    ``t_end`` [s] extends the axis of an incomplete log to the planned end of the task, so it
    shows how far the run got.
    """
    ax.set_ylabel(ylabel)
    if xlabel:
        ax.set_xlabel("time t [s]")
    if title:
        ax.set_title(title, loc="left")
    if log.n_steps:
        hi = float(log.t[-1])
        if not log.complete and t_end is not None:
            hi = max(hi, t_end)
        ax.set_xlim(float(log.t[0]), hi if hi > log.t[0] else float(log.t[0]) + 1.0)
    mark_incomplete(ax, log)


def mark_incomplete(ax: Axes, log: LogData, color: str = INCOMPLETE_COLOR) -> None:
    """Vertical line at the last step of an incomplete log, with the error text."""
    if log.complete or not log.n_steps:
        return
    t_end = float(log.t[-1])
    ax.axvline(t_end, color=color, ls="-.", lw=1.0)
    text = textwrap.shorten(f"incomplete: {log.error or 'run stopped early'}", 70)
    ax.text(
        0.01,
        0.97,
        text,
        transform=ax.transAxes,
        ha="left",
        va="top",
        fontsize=6.5,
        color=color,
        bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.8, "pad": 1.0},
    )


def limit_lines(
    ax: Axes,
    values: Sequence[float] | np.ndarray,
    label: str,
    *,
    symmetric: bool = False,
    view: tuple[float, float] | None = None,
) -> list[float]:
    """Dashed horizontal limit lines at ``values`` (and ``-values``), labelled once.

    Args:
        ax: axes to draw on (the lines extend its y data limits, so they are always visible).
        values: limit values in the axis' unit; non-finite ones are ignored, duplicates merged.
        label: text such as ``"peak"``; the value range and unit are appended by the caller.
        symmetric: also draw ``-values`` (torque magnitudes).
        view: ``(low, high)`` y range the lines must fall in (``None``: any); the levels
            outside are not drawn, so small values keep their own scale.

    Returns:
        The levels left out because they fall outside ``view``.
    """
    finite = sorted({round(float(v), 9) for v in np.asarray(values, float) if math.isfinite(v)})
    if not finite:
        return []
    levels = finite + ([-v for v in finite if v != 0.0] if symmetric else [])
    outside = [v for v in levels if view is not None and not view[0] <= v <= view[1]]
    levels = [v for v in levels if v not in outside]
    if not levels:
        return outside
    for v in levels:
        ax.axhline(v, color=LIMIT_COLOR, ls="--", lw=0.8, zorder=1.5)
    top = max(levels)
    # Above its line, so the next (lower) limit line does not run through it.
    ax.annotate(
        label,
        xy=(0.995, top),
        xycoords=("axes fraction", "data"),
        xytext=(0, 1.0),
        textcoords="offset points",
        ha="right",
        va="bottom",
        fontsize=6.5,
        color=LIMIT_COLOR,
        bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.75, "pad": 0.4},
        zorder=6,
    )
    lo, hi = ax.get_ylim()
    ax.update_datalim([(ax.dataLim.x0, top + 0.12 * (max(hi, top) - min(lo, top)))])
    return outside


def limit_label(name: str, values: np.ndarray, unit: str, symmetric: bool = False) -> str:
    """``"peak ±56–60 N·m"``."""
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return name
    lo, hi = float(np.min(finite)), float(np.max(finite))
    span = f"{hi:g}" if math.isclose(lo, hi) else f"{lo:g}–{hi:g}"
    return f"{name} {'±' if symmetric else ''}{span} {unit}"


def torque_limits(
    ax: Axes,
    log: LogData,
    joints: Sequence[int],
    *,
    symmetric: bool = True,
    view: tuple[float, float] | None = None,
) -> list[str]:
    """Peak and rated torque limits of ``joints`` as dashed lines (at ± on a signed torque
    axis; ``symmetric=False`` for an axis of torque magnitudes). ``view``: see
    :func:`limit_lines`. Returns the labels of the limits left out of ``view``."""
    meta = log.meta
    off: list[str] = []
    for name, values in (("peak", meta.torque_peak[joints]), ("rated", meta.torque_rated[joints])):
        text = limit_label(name, values, "N·m", symmetric)
        outside = limit_lines(ax, values, text, symmetric=symmetric, view=view)
        finite = values[np.isfinite(values)]
        levels = len(set(np.round(finite, 9))) * (2 if symmetric else 1)
        if outside and len(outside) >= levels:  # none of its lines is drawn
            off.append(text)
    return off


def data_view(ax: Axes, lines: Sequence[Line2D], grow: float = 0.6) -> tuple[float, float]:
    """The y range of ``lines`` widened by ``grow`` of its span each way (limit lines within it
    are drawn; farther ones would flatten the data)."""
    parts = [np.asarray(line.get_ydata(), float).ravel() for line in lines]
    ys = np.concatenate(parts) if parts else np.empty(0)
    ys = ys[np.isfinite(ys)]
    if ys.size == 0:
        return (-math.inf, math.inf)
    lo, hi = float(ys.min()), float(ys.max())
    span = max(hi - lo, 1e-9, 0.05 * max(abs(lo), abs(hi)))
    return (lo - grow * span, hi + grow * span)


def off_scale_note(ax: Axes, labels: Sequence[str]) -> None:
    """Name the limits left off a panel's scale, above the panel's top right corner (never over
    its data)."""
    if not labels:
        return
    ax.set_title(
        "off scale: " + ", ".join(labels), loc="right", fontsize=6.0, color=LIMIT_COLOR, pad=1.5
    )


def thrust_limits(ax: Axes, log: LogData) -> None:
    """``thrust_max`` (and a non-zero ``thrust_min``) as dashed lines."""
    meta = log.meta
    limit_lines(ax, meta.thrust_max, limit_label("λ max", meta.thrust_max, "N"))
    if np.any(meta.thrust_min[np.isfinite(meta.thrust_min)] != 0.0):
        limit_lines(ax, meta.thrust_min, limit_label("λ min", meta.thrust_min, "N"))


def column_lines(
    ax: Axes,
    t: np.ndarray,
    values: np.ndarray,
    labels: Sequence[str],
    line_colors: Sequence[str],
    **kwargs: Any,
) -> list[Line2D]:
    """One line per column of ``values`` ``(N, K)``."""
    out: list[Line2D] = []
    for k, label in enumerate(labels):
        out.extend(ax.plot(t, values[:, k], color=line_colors[k], label=label, **kwargs))
    return out


#: Line style of a target under its tracked line: a thick pale band (see :func:`pos_vel_axes`).
TARGET_STYLE = "target"


def _styled(ax: Axes, t: np.ndarray, values: np.ndarray, ls: str, color: str) -> None:
    """A line of ``pos_vel_axes``: :data:`TARGET_STYLE` draws a thick pale band below."""
    if ls == TARGET_STYLE:
        ax.plot(t, values, color=color, lw=3.2, alpha=0.35, solid_capstyle="butt", zorder=1.8)
    else:
        ax.plot(t, values, color=color, ls=ls, zorder=2.2)


def pos_vel_axes(
    ax: Axes,
    t: np.ndarray,
    pos: Sequence[tuple[np.ndarray, str]],
    vel: Sequence[tuple[np.ndarray, str]],
    pos_label: str,
    vel_label: str,
) -> Axes:
    """Position on the left axis (blue), velocity on a twin right axis (orange).

    ``pos``/``vel`` are ``(values, linestyle)`` pairs (linestyle :data:`TARGET_STYLE`: a thick
    pale band); the axis labels carry the colours, so no legend is needed. Returns the twin axis.
    """
    c_pos, c_vel = PALETTE[0], PALETTE[1]
    for values, ls in pos:
        _styled(ax, t, values, ls, c_pos)
    twin = ax.twinx()
    twin.grid(False)
    for values, ls in vel:
        _styled(twin, t, values, ls, c_vel)
    ax.set_ylabel(pos_label, color=c_pos)
    twin.set_ylabel(vel_label, color=c_vel)
    ax.tick_params(axis="y", colors=c_pos)
    twin.tick_params(axis="y", colors=c_vel)
    return twin


def headroom(*axes: Axes, fraction: float = 0.3) -> None:
    """Extend the top of each axis' y range by ``fraction`` (room for a legend)."""
    for ax in axes:
        lo, hi = ax.get_ylim()
        ax.set_ylim(lo, hi + fraction * (hi - lo))


def omitted_note(names: Sequence[str], what: str) -> str | None:
    """Legend title naming the joints left out because their values are negligible."""
    if not names:
        return None
    return f"not shown ({what} < 1 % of the largest): " + ", ".join(names)


def figure_legend(
    parent: FigureBase,
    handles: Sequence[Line2D],
    ncol: int,
    title: str | None = None,
) -> None:
    """One legend below all panels."""
    n = len(handles)
    cols = n if n <= ncol + 1 else math.ceil(n / math.ceil(n / ncol))
    parent.legend(
        handles=list(handles),
        loc="outside lower center",
        ncol=max(1, cols),
        title=title,
        title_fontsize=6.5,
        fontsize=7,
        frameon=False,
    )


def colorline(ax: Axes, xy: np.ndarray, t: np.ndarray, cmap: Colormap, lw: float = 1.6) -> Any:
    """A polyline ``(N, 2)`` coloured by ``t``; returns the collection (for a colorbar)."""
    segs = np.stack([xy[:-1], xy[1:]], axis=1)
    lc = LineCollection(list(segs), cmap=cmap, norm=Normalize(float(t[0]), float(t[-1])), lw=lw)
    lc.set_array(0.5 * (t[:-1] + t[1:]))
    ax.add_collection(lc)
    ax.update_datalim(xy)
    ax.autoscale_view()
    return lc


def direction_arrows(ax: Axes, xy: np.ndarray, count: int = 10, color: str = "0.15") -> None:
    """Arrow heads along a polyline ``(N, 2)`` showing the direction of travel."""
    n = len(xy)
    if n < 3:
        return
    for k in np.linspace(n * 0.04, n * 0.96, count).astype(int):
        k = min(max(int(k), 1), n - 2)
        ax.annotate(
            "",
            xy=xy[k + 1],
            xytext=xy[k - 1],
            arrowprops={"arrowstyle": "-|>", "color": color, "lw": 0.8, "mutation_scale": 9},
        )


def plane_labels(ax: Axes, plane: tuple[int, int], unit: str = "m") -> None:
    """Axis labels of a world plane, equal aspect."""
    ax.set_xlabel(f"{AXIS_NAMES[plane[0]]} [{unit}]")
    ax.set_ylabel(f"{AXIS_NAMES[plane[1]]} [{unit}]")
    ax.set_aspect("equal", adjustable="datalim")
