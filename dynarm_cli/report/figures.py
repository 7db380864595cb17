"""The report's figures, drawn on :class:`matplotlib.figure.Figure` objects (no pyplot).

Imported lazily by :mod:`dynarm_cli.report.render`. Every figure takes its joint and rotor
counts, names and limits from the log's metadata, so it works for any robot. Time series are
downsampled to at most :data:`MAX_POINTS` points per line. Units: time [s], angles [rad],
joint velocity [rad/s], torque [N·m], thrust [N], positions [m] (errors [mm]), velocity [m/s].
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, cast

import matplotlib
import numpy as np
from cycler import cycler
from matplotlib.axes import Axes
from matplotlib.cm import ScalarMappable
from matplotlib.collections import LineCollection
from matplotlib.colors import Colormap, ListedColormap, Normalize
from matplotlib.figure import Figure, FigureBase, SubFigure
from matplotlib.lines import Line2D

from dynarm_cli.log.records import LogData
from dynarm_cli.report.kinematics import Snapshot, SnapshotUnavailableError, robot_snapshots
from dynarm_cli.report.select import LogInfo, PlannedFigure, Skipped

#: Largest number of points drawn per line.
MAX_POINTS = 1000
#: Figure width [in] (a two-column paper's text width).
FIG_WIDTH = 7.2
#: A skeleton joint "moves" (gets a Fig. 5 panel) when its angle range exceeds this [rad].
MOVING_JOINT_RANGE = 0.05
#: Most tick intervals per axis (fewer, larger tick labels lay out and draw faster).
TICK_BINS = 6
#: Number of robot snapshots in Fig. 5(1).
SNAPSHOTS = 8
#: Colours of the controllers in the baselines figure.
CONTROLLER_COLORS = {"integrated": "#0072B2", "separated": "#D55E00", "quasi_static": "#009E73"}
#: Colour-blind-safe line colours (Okabe-Ito, then tab10 for more lines).
PALETTE: tuple[str, ...] = (
    "#0072B2",
    "#D55E00",
    "#009E73",
    "#CC79A7",
    "#E69F00",
    "#56B4E9",
    "#000000",
    "#F0E442",
)
#: Rotor line colours (Paul Tol's muted scheme), distinct from the joint colours.
ROTOR_PALETTE: tuple[str, ...] = (
    "#332288",
    "#88CCEE",
    "#999933",
    "#CC6677",
    "#DDCC77",
    "#882255",
    "#44AA99",
    "#117733",
    "#AA4499",
)
_LIMIT_COLOR = "0.35"
_INCOMPLETE_COLOR = "#C00000"
_AXIS = "xyz"

#: Matplotlib settings of every report figure (paper-like: small serif-free fonts, fine grid).
STYLE: dict[str, Any] = {
    "font.size": 8.5,
    "axes.titlesize": 8.5,
    "axes.labelsize": 8.5,
    "xtick.labelsize": 7.5,
    "ytick.labelsize": 7.5,
    "legend.fontsize": 7.0,
    "legend.framealpha": 0.85,
    "legend.handlelength": 1.8,
    "axes.grid": True,
    "grid.linewidth": 0.4,
    "grid.alpha": 0.6,
    "grid.linestyle": ":",
    "lines.linewidth": 1.1,
    "axes.linewidth": 0.6,
    "axes.prop_cycle": cycler(color=list(PALETTE)),
    "mathtext.default": "regular",
    "figure.dpi": 100,
    "savefig.dpi": 150,
    "svg.fonttype": "none",
    "svg.hashsalt": "dynarm",
    "pdf.fonttype": 3,
}


@contextmanager
def report_style() -> Iterator[None]:
    """Apply :data:`STYLE` for the duration of the block (the global rcParams are restored)."""
    with matplotlib.rc_context(cast(Any, STYLE)):
        yield


class CannotDrawError(Exception):
    """A figure cannot be drawn from its logs (the message is the reason)."""


@dataclass
class DrawContext:
    """Caches shared by the drawings of one report, and what was skipped while drawing."""

    snapshots: dict[int, list[Snapshot] | str] = field(default_factory=dict)
    skipped: list[Skipped] = field(default_factory=list)

    def skip(self, figure: str, reason: str) -> None:
        """Record a skipped panel once."""
        entry = Skipped(figure, reason)
        if entry not in self.skipped:
            self.skipped.append(entry)

    def robot_snapshots(self, log: LogData) -> list[Snapshot] | str:
        """Snapshots of ``log`` (computed once) or the reason they are unavailable."""
        key = id(log)
        if key not in self.snapshots:
            try:
                self.snapshots[key] = robot_snapshots(log, SNAPSHOTS)
            except SnapshotUnavailableError as exc:
                self.snapshots[key] = str(exc)
        return self.snapshots[key]


# ------------------------------------------------------------------------------------------
# helpers


def sample_index(n: int, max_points: int = MAX_POINTS) -> np.ndarray:
    """Indices of at most ``max_points`` (+1) evenly strided steps of ``n``, the last included."""
    if n <= max_points:
        return np.arange(n)
    stride = math.ceil(n / max_points)
    return np.unique(np.r_[np.arange(0, n, stride), n - 1])


def colors(n: int, palette: Sequence[str] = PALETTE) -> list[str]:
    """``n`` distinct line colours (``palette`` first, then tab20)."""
    if n <= len(palette):
        return list(palette[:n])
    cmap = matplotlib.colormaps["tab20"]
    return [matplotlib.colors.to_hex(cmap(k % 20)) for k in range(n)]


def rotor_colors(n: int) -> list[str]:
    """``n`` rotor line colours."""
    return colors(n, ROTOR_PALETTE)


def _skeleton_index(log: LogData) -> list[int]:
    """Columns of the skeleton joints (every joint when the log names none)."""
    meta = log.meta
    names = meta.skeleton_joints or meta.joint_names
    return [meta.joint_names.index(n) for n in names]


def _main_axis(points: np.ndarray) -> int:
    """World axis (0 = x, 1 = y, 2 = z) along which ``points`` ``(N, 3)`` spread most."""
    return int(np.argmax(np.ptp(points, axis=0))) if len(points) else 2


def _ordered(a: int, b: int) -> tuple[int, int]:
    """(horizontal, vertical) axes of a view: z is vertical when it is in the plane."""
    if b == 2 or a == 2:
        return (b, a) if a == 2 else (a, b)
    return (min(a, b), max(a, b))


def view_plane(ee: np.ndarray, body: np.ndarray | None = None) -> tuple[int, int]:
    """World plane ``(horizontal, vertical)`` of a side view of a motion.

    The plane holds the axis the end effector ``ee`` ``(N, 3)`` moves most along. It is the
    plane of the end effector's two widest ranges, unless the second range is under a quarter
    of the first (a motion along one line, e.g. the paper's vertical swing-up): then the second
    axis is the one along which the robot's points ``body`` ``(M, 3)`` spread most, so the view
    is from the side of the arm (x–z for the paper's task). Ties prefer z, then x, then y.
    """
    spread = np.ptp(ee, axis=0) if len(ee) else np.zeros(3)
    order = sorted(range(3), key=lambda a: (-round(float(spread[a]), 6), (1, 2, 0)[a]))
    main, second = order[0], order[1]
    if spread[second] < 0.25 * spread[main] and body is not None and len(body):
        reach = np.ptp(np.concatenate([body, ee]), axis=0)
        others = [a for a in range(3) if a != main]
        second = max(others, key=lambda a: (round(float(reach[a]), 6), -a))
    return _ordered(main, second)


def _task_plane(info: LogInfo) -> tuple[int, int]:
    """Axes of the task's plane (``task.plane``, e.g. ``"yz"``), else of the target's spread."""
    plane = str(info.task.get("plane", "")) if info.task is not None else ""
    if len(plane) == 2 and all(c in _AXIS for c in plane) and plane[0] != plane[1]:
        return _AXIS.index(plane[0]), _AXIS.index(plane[1])
    return view_plane(info.log.ee_pos_target)


def task_end(info: LogInfo) -> float | None:
    """Planned end time of the task [s] (``duration`` or the last waypoint time, plus
    ``hold_after``), or ``None`` when the task does not say."""
    task = info.task or {}
    hold = task.get("hold_after", 0.0)
    end = task.get("duration")
    if end is None and isinstance(task.get("times"), list) and task["times"]:
        end = task["times"][-1]
    try:
        return float(end) + float(hold or 0.0) if end is not None else None
    except (TypeError, ValueError):
        return None


def _time_series_axes(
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
    _mark_incomplete(ax, log)


def _mark_incomplete(ax: Axes, log: LogData, color: str = _INCOMPLETE_COLOR) -> None:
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


def _limit_lines(
    ax: Axes, values: Sequence[float] | np.ndarray, label: str, *, symmetric: bool = False
) -> None:
    """Dashed horizontal limit lines at ``values`` (and ``-values``), labelled once.

    Args:
        ax: axes to draw on (the lines extend its y data limits, so they are always visible).
        values: limit values in the axis' unit; non-finite ones are ignored, duplicates merged.
        label: text such as ``"peak"``; the value range and unit are appended by the caller.
        symmetric: also draw ``-values`` (torque magnitudes).
    """
    finite = sorted({round(float(v), 9) for v in np.asarray(values, float) if math.isfinite(v)})
    if not finite:
        return
    levels = finite + ([-v for v in finite if v != 0.0] if symmetric else [])
    for v in levels:
        ax.axhline(v, color=_LIMIT_COLOR, ls="--", lw=0.8, zorder=1.5)
    top = max(levels)
    ax.annotate(
        label,
        xy=(0.995, top),
        xycoords=("axes fraction", "data"),
        xytext=(0, -1.5),
        textcoords="offset points",
        ha="right",
        va="top",
        fontsize=6.5,
        color=_LIMIT_COLOR,
        bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.75, "pad": 0.6},
        zorder=6,
    )


def _limit_label(name: str, values: np.ndarray, unit: str, symmetric: bool = False) -> str:
    """``"peak ±56–60 N·m"``."""
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return name
    lo, hi = float(np.min(finite)), float(np.max(finite))
    span = f"{hi:g}" if math.isclose(lo, hi) else f"{lo:g}–{hi:g}"
    return f"{name} {'±' if symmetric else ''}{span} {unit}"


def _torque_limits(ax: Axes, log: LogData, joints: Sequence[int]) -> None:
    """Peak and rated torque limits of ``joints`` as dashed lines."""
    meta = log.meta
    for name, values in (("peak", meta.torque_peak[joints]), ("rated", meta.torque_rated[joints])):
        _limit_lines(ax, values, _limit_label(name, values, "N·m", True), symmetric=True)


def _thrust_limits(ax: Axes, log: LogData) -> None:
    """``thrust_max`` (and a non-zero ``thrust_min``) as dashed lines."""
    meta = log.meta
    _limit_lines(ax, meta.thrust_max, _limit_label("λ max", meta.thrust_max, "N"))
    if np.any(meta.thrust_min[np.isfinite(meta.thrust_min)] != 0.0):
        _limit_lines(ax, meta.thrust_min, _limit_label("λ min", meta.thrust_min, "N"))


def _lines(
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


def _pos_vel_axes(
    ax: Axes,
    t: np.ndarray,
    pos: Sequence[tuple[np.ndarray, str]],
    vel: Sequence[tuple[np.ndarray, str]],
    pos_label: str,
    vel_label: str,
) -> Axes:
    """Position on the left axis (blue), velocity on a twin right axis (orange).

    ``pos``/``vel`` are ``(values, linestyle)`` pairs; the axis labels carry the colours, so
    no legend is needed. Returns the twin axis.
    """
    c_pos, c_vel = PALETTE[0], PALETTE[1]
    for values, ls in pos:
        ax.plot(t, values, color=c_pos, ls=ls)
    twin = ax.twinx()
    twin.grid(False)
    for values, ls in vel:
        twin.plot(t, values, color=c_vel, ls=ls)
    ax.set_ylabel(pos_label, color=c_pos)
    twin.set_ylabel(vel_label, color=c_vel)
    ax.tick_params(axis="y", colors=c_pos)
    twin.tick_params(axis="y", colors=c_vel)
    return twin


def _headroom(*axes: Axes, fraction: float = 0.3) -> None:
    """Extend the top of each axis' y range by ``fraction`` (room for a legend)."""
    for ax in axes:
        lo, hi = ax.get_ylim()
        ax.set_ylim(lo, hi + fraction * (hi - lo))


def relevant_columns(
    arrays: Sequence[np.ndarray], columns: Sequence[int], fraction: float = 0.01
) -> tuple[list[int], list[int]]:
    """Split ``columns`` into those whose peak |value| over ``arrays`` reaches ``fraction`` of
    the largest peak, and the negligible rest (e.g. yaw joints of a motion in a vertical plane).
    """
    if not columns:
        return [], []
    peaks = np.zeros(len(columns))
    for arr in arrays:
        if arr.size:
            peaks = np.maximum(peaks, np.max(np.abs(arr[:, list(columns)]), axis=0))
    top = float(np.max(peaks))
    keep = [c for c, p in zip(columns, peaks, strict=True) if p >= fraction * top]
    return keep, [c for c in columns if c not in keep]


def _omitted_note(names: Sequence[str], what: str) -> str | None:
    """Legend title naming the joints left out because their values are negligible."""
    if not names:
        return None
    return f"not shown ({what} < 1 % of the largest): " + ", ".join(names)


def _figure_legend(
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


def _faded_cmap(name: str = "Blues", lo: float = 0.35) -> Colormap:
    """``name`` without its palest part (early snapshots stay visible)."""
    base = matplotlib.colormaps[name]
    return ListedColormap(base(np.linspace(lo, 1.0, 256)), name=f"{name}_faded")


def _colorline(ax: Axes, xy: np.ndarray, t: np.ndarray, cmap: Colormap, lw: float = 1.6) -> Any:
    """A polyline ``(N, 2)`` coloured by ``t``; returns the collection (for a colorbar)."""
    segs = np.stack([xy[:-1], xy[1:]], axis=1)
    lc = LineCollection(list(segs), cmap=cmap, norm=Normalize(float(t[0]), float(t[-1])), lw=lw)
    lc.set_array(0.5 * (t[:-1] + t[1:]))
    ax.add_collection(lc)
    ax.update_datalim(xy)
    ax.autoscale_view()
    return lc


def _direction_arrows(ax: Axes, xy: np.ndarray, count: int = 10, color: str = "0.15") -> None:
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


def _plane_labels(ax: Axes, plane: tuple[int, int], unit: str = "m") -> None:
    """Axis labels of a world plane, equal aspect."""
    ax.set_xlabel(f"{_AXIS[plane[0]]} [{unit}]")
    ax.set_ylabel(f"{_AXIS[plane[1]]} [{unit}]")
    ax.set_aspect("equal", adjustable="datalim")


# ------------------------------------------------------------------------------------------
# Fig. 5: planned motion


def moving_joints(log: LogData, threshold: float = MOVING_JOINT_RANGE) -> list[int]:
    """Skeleton joints whose angle range exceeds ``threshold`` [rad] (at least the widest one)."""
    idx = _skeleton_index(log)
    if not idx or not log.n_steps:
        return []
    ranges = np.ptp(log.q[:, idx], axis=0)
    moving = [j for j, r in zip(idx, ranges, strict=True) if r > threshold]
    return moving or [idx[int(np.argmax(ranges))]]


def _draw_snapshots(ax: Axes, info: LogInfo, snaps: list[Snapshot], parent: FigureBase) -> None:
    """Fig. 5(1): the robot at ``snaps``, faded from early to late, with thrust arrows."""
    log = info.log
    pts = np.concatenate([*[s.joints for s in snaps], *[s.rotor_pos for s in snaps]], axis=0)
    plane = view_plane(log.ee_pos, pts)
    a, b = plane
    reach = float(np.max(np.linalg.norm(pts, axis=1))) or 1.0
    half_bar = 0.04 * reach
    lam_max = max(float(np.max(s.thrust)) for s in snaps) if snaps else 0.0
    scale = 0.18 * reach / lam_max if lam_max > 0 else 0.0  # [m/N]
    cmap = _faded_cmap("Blues")
    t0, t1 = snaps[0].t, snaps[-1].t
    norm = Normalize(t0, t1 if t1 > t0 else t0 + 1.0)
    tips: list[np.ndarray] = []
    for k, s in enumerate(snaps):
        c = cmap(norm(s.t))
        alpha = 0.35 + 0.65 * (k / max(len(snaps) - 1, 1))
        ax.add_collection(
            LineCollection(list(s.links[:, :, [a, b]]), colors=[c], lw=2.2, alpha=alpha, zorder=3)
        )
        if len(s.joints):
            ax.plot(
                s.joints[:, a], s.joints[:, b], "o", ms=3.2, color=c, alpha=alpha, mec="none",
                zorder=4,
            )  # fmt: skip
        axis2 = s.rotor_axis[:, [a, b]]
        norms = np.linalg.norm(axis2, axis=1, keepdims=True)
        unit = np.divide(axis2, norms, out=np.zeros_like(axis2), where=norms > 1e-9)
        across = np.stack([-unit[:, 1], unit[:, 0]], axis=1)
        p = s.rotor_pos[:, [a, b]]
        bars = np.stack([p - half_bar * across, p + half_bar * across], axis=1)
        ax.add_collection(LineCollection(list(bars), colors=["0.1"], lw=2.0, alpha=alpha, zorder=5))
        vec = axis2 * (s.thrust * scale)[:, None]
        if scale > 0:
            ax.quiver(
                p[:, 0], p[:, 1], vec[:, 0], vec[:, 1], angles="xy", scale_units="xy",
                scale=1.0, color=PALETTE[1], alpha=alpha, width=0.0045, zorder=6,
            )  # fmt: skip
            tips.append(p + vec)
    ax.plot(0.0, 0.0, marker="s", color="k", ms=5, zorder=7)
    ax.plot(log.ee_pos[:, a], log.ee_pos[:, b], "--", color="0.3", lw=0.9, zorder=2)
    for group in [*tips, *[s.links.reshape(-1, 3)[:, [a, b]] for s in snaps]]:
        ax.update_datalim(group)
    ax.autoscale_view()
    _plane_labels(ax, plane)
    per = 0.1 / scale if scale > 0 else math.nan
    handles = [
        Line2D([], [], color=cmap(1.0), lw=2.2, marker="o", ms=3, label="links, joints"),
        Line2D([], [], color="0.1", lw=2.0, label="rotor"),
        Line2D([], [], color=PALETTE[1], lw=1.2, label=f"thrust λ ({per:.3g} N per 0.1 m)"),
        Line2D([], [], color="0.3", lw=0.9, ls="--", label="end-effector path"),
    ]
    ax.legend(handles=handles, loc="best", fontsize=6.5)
    sm = ScalarMappable(norm=norm, cmap=cmap)
    parent.colorbar(sm, ax=ax, label="snapshot time [s]", shrink=0.85, pad=0.01, aspect=25)


def _draw_ee_path_only(ax: Axes, info: LogInfo, reason: str) -> None:
    """Fig. 5(1) without a robot model: the planned and target end-effector paths."""
    log = info.log
    plane = view_plane(np.concatenate([log.ee_pos, log.ee_pos_target]))
    a, b = plane
    ax.plot(log.ee_pos_target[:, a], log.ee_pos_target[:, b], "--", color="0.3", label="target")
    ax.plot(log.ee_pos[:, a], log.ee_pos[:, b], color=PALETTE[0], label="planned")
    ax.plot(log.ee_pos[0, a], log.ee_pos[0, b], "o", color=PALETTE[0], ms=4)
    _plane_labels(ax, plane)
    ax.legend(loc="best", fontsize=6.5)
    ax.text(
        0.01,
        0.02,
        "\n".join(textwrap.wrap(f"robot snapshots skipped: {reason}", 60)),
        transform=ax.transAxes,
        fontsize=6.5,
        color=_INCOMPLETE_COLOR,
        va="bottom",
    )


def draw_fig5(parent: FigureBase, planned: PlannedFigure, ctx: DrawContext) -> None:
    """Fig. 5: (1) snapshots, (2) end-effector position/velocity, (3)– moving joints."""
    info = planned.logs[0]
    log = info.log
    joints = moving_joints(log)
    ncols = 3
    rows = max(1, math.ceil(len(joints) / ncols))
    gs = parent.add_gridspec(1 + rows, ncols, height_ratios=[2.0] + [1.0] * rows)
    ax1 = parent.add_subplot(gs[0, :2])
    snaps = ctx.robot_snapshots(log)
    if isinstance(snaps, str):
        ctx.skip(f"{planned.spec.key} snapshots", f"log {info.source}: {snaps}")
        _draw_ee_path_only(ax1, info, snaps)
        ax1.set_title("(1) end-effector path", loc="left")
    else:
        _draw_snapshots(ax1, info, snaps, parent)
        ax1.set_title("(1) planned motion", loc="left")
    idx = sample_index(log.n_steps)
    t = log.t[idx]
    axis = _main_axis(log.ee_pos_target)
    name = _AXIS[axis]
    ax2 = parent.add_subplot(gs[0, 2])
    _pos_vel_axes(
        ax2,
        t,
        [(log.ee_pos_target[idx, axis], "--"), (log.ee_pos[idx, axis], "-")],
        [(log.ee_vel_target[idx, axis], "--"), (log.ee_vel[idx, axis], "-")],
        f"position {name} [m]",
        f"velocity v{name} [m/s]",
    )
    _time_series_axes(ax2, f"position {name} [m]", log, title=f"(2) end effector, {name}")
    ax2.legend(
        handles=[
            Line2D([], [], color="0.2", ls="--", label="target"),
            Line2D([], [], color="0.2", ls="-", label="planned"),
        ],
        loc="upper center",
        bbox_to_anchor=(0.5, -0.2),
        ncol=2,
        fontsize=6.5,
        frameon=False,
    )
    first_joint_ax: Axes | None = None
    for k, j in enumerate(joints):
        ax = parent.add_subplot(gs[1 + k // ncols, k % ncols], sharex=first_joint_ax)
        first_joint_ax = first_joint_ax or ax
        # Only the lowest panel of each column labels the (shared) time axis.
        bottom = k + ncols >= len(joints)
        _pos_vel_axes(
            ax,
            t,
            [(log.q[idx, j], "-")],
            [(log.qd[idx, j], "-")],
            "angle q [rad]",
            "velocity q̇ [rad/s]",
        )
        _time_series_axes(
            ax, "angle q [rad]", log, xlabel=bottom, title=f"({3 + k}) {log.meta.joint_names[j]}"
        )
        if not bottom:
            ax.tick_params(axis="x", labelbottom=False)


# ------------------------------------------------------------------------------------------
# Fig. 6: weight cases


def draw_fig6(parent: FigureBase, planned: PlannedFigure, ctx: DrawContext) -> None:
    """Fig. 6: rows = weight cases; columns = thrust, joint torque, thrust moment Bλ."""
    rows = planned.logs
    axes = parent.subplots(len(rows), 3, sharex=True, sharey="col", squeeze=False)
    first = rows[0].log
    meta = first.meta
    sk, dropped = relevant_columns(
        [a for r in rows for a in (r.log.tau, r.log.tau_by_thrust)], _skeleton_index(first)
    )
    sk_names = [meta.joint_names[j] for j in sk]
    j_colors = colors(len(sk))
    r_colors = rotor_colors(meta.nr)
    titles = ("thrust λ", "joint torque τ", "moment by thrust Bλ")
    handles: list[Line2D] = []
    for r, info in enumerate(rows):
        log = info.log
        idx = sample_index(log.n_steps)
        t = log.t[idx]
        ax_l, ax_tau, ax_b = axes[r]
        h_rotors = _lines(ax_l, t, log.thrust[idx], log.meta.rotor_names, r_colors)
        _thrust_limits(ax_l, log)
        h_joints = _lines(ax_tau, t, log.tau[idx][:, sk], sk_names, j_colors)
        _torque_limits(ax_tau, log, sk)
        _lines(ax_b, t, log.tau_by_thrust[idx][:, sk], sk_names, j_colors)
        last = r == len(rows) - 1
        _time_series_axes(ax_l, f"{info.short_variant}\nλ [N]", log, xlabel=last)
        _time_series_axes(ax_tau, "τ [N·m]", log, xlabel=last)
        _time_series_axes(ax_b, "Bλ [N·m]", log, xlabel=last)
        ax_l.yaxis.label.set_fontweight("bold")
        if r == 0:
            handles = h_rotors + h_joints
            for ax, title in zip(axes[0], titles, strict=True):
                ax.set_title(title)
    note = _omitted_note([meta.joint_names[j] for j in dropped], "|τ| and |Bλ|")
    _figure_legend(parent, handles, ncol=6, title=note)


# ------------------------------------------------------------------------------------------
# Fig. 7-9: simulation


def draw_fig7(parent: FigureBase, planned: PlannedFigure, ctx: DrawContext) -> None:
    """Fig. 7: simulated end-effector position, velocity (vs target) and error norm."""
    info = planned.logs[0]
    log = info.log
    idx = sample_index(log.n_steps)
    t = log.t[idx]
    axis = _main_axis(log.ee_pos_target)
    name = _AXIS[axis]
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
    _time_series_axes(
        ax_p, f"{name} [m]", log, xlabel=False, title=f"(a) end-effector {name}", t_end=end
    )
    _time_series_axes(
        ax_v, f"v{name} [m/s]", log, xlabel=False, title=f"(b) velocity v{name}", t_end=end
    )
    _time_series_axes(ax_e, "error [mm]", log, title="(c) position error norm", t_end=end)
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
    _headroom(ax_e, fraction=0.15)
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
    plane = _task_plane(info)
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
    lc = _colorline(ax, xy, t, cmap)
    _direction_arrows(ax, xy)
    ax.plot(*xy[0], "o", color="0.15", ms=5, mfc="none", label="start")
    _plane_labels(ax, plane)
    ax.set_title(f"(b) {_AXIS[plane[0]]}–{_AXIS[plane[1]]} plane", loc="left")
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
    sk, dropped = relevant_columns([log.tau_applied, log.qd], _skeleton_index(log))
    names = [log.meta.joint_names[j] for j in sk]
    j_colors = colors(len(sk))
    (ax_p, ax_tau), (ax_v, ax_l) = parent.subplots(2, 2)
    plane = _task_plane(info)
    a, b = plane
    err = 1e3 * float(np.max(np.linalg.norm(log.ee_pos - log.ee_pos_target, axis=1)))
    ax_p.plot(log.ee_pos_target[idx, a], log.ee_pos_target[idx, b], "--", color="0.2",
              label="target")  # fmt: skip
    ax_p.plot(log.ee_pos[idx, a], log.ee_pos[idx, b], color=PALETTE[0], lw=0.9,
              label=f"actual (max error {err:.1f} mm)")  # fmt: skip
    ax_p.plot(log.ee_pos[0, a], log.ee_pos[0, b], "o", color=PALETTE[0], ms=4, mfc="none")
    _plane_labels(ax_p, plane)
    ax_p.set_title(f"(a) end effector, {_AXIS[a]}–{_AXIS[b]} plane", loc="left")
    lo, hi = log.ee_pos_target[:, b].min(), log.ee_pos_target[:, b].max()
    ax_p.update_datalim([[float(log.ee_pos_target[0, a]), hi + 0.25 * (hi - lo)]])
    ax_p.autoscale_view()
    ax_p.legend(loc="upper center", ncol=2, fontsize=6.5)
    _mark_incomplete(ax_p, log)
    handles = _lines(ax_tau, t, log.tau_applied[idx][:, sk], names, j_colors)
    _torque_limits(ax_tau, log, sk)
    _time_series_axes(
        ax_tau, "τ [N·m]", log, title="(b) applied joint torque", t_end=task_end(info)
    )
    _lines(ax_v, t, log.qd[idx][:, sk], names, j_colors)
    vmax = log.meta.velocity_max[sk]
    peak_qd = float(np.max(np.abs(log.qd[:, sk]))) if sk else 0.0
    near = vmax[np.isfinite(vmax) & (peak_qd > 0.5 * vmax)]
    if near.size:
        _limit_lines(ax_v, near, _limit_label("max", near, "rad/s", True), symmetric=True)
    _time_series_axes(ax_v, "q̇ [rad/s]", log, title="(c) joint velocity", t_end=task_end(info))
    r_handles = _lines(
        ax_l, t, log.thrust_applied[idx], log.meta.rotor_names, rotor_colors(log.meta.nr)
    )
    _thrust_limits(ax_l, log)
    _time_series_axes(ax_l, "λ [N]", log, title="(d) applied thrust", t_end=task_end(info))
    note = _omitted_note([log.meta.joint_names[j] for j in dropped], "|τ| and |q̇|")
    _figure_legend(parent, handles + r_handles, ncol=5, title=note)


def draw_baselines(parent: FigureBase, planned: PlannedFigure, ctx: DrawContext) -> None:
    """Controllers overlaid: ee error, peak applied torque per joint, largest applied thrust."""
    sims = planned.logs
    first = sims[0].log
    sk, _ = relevant_columns(
        [s.log.tau_applied for s in sims if s.log.tau_applied is not None], _skeleton_index(first)
    )
    names = [first.meta.joint_names[j] for j in sk]
    gs = parent.add_gridspec(2, 2, height_ratios=[1.0, 1.15])
    ax_e = parent.add_subplot(gs[0, :])
    ax_b = parent.add_subplot(gs[1, 0])
    ax_l = parent.add_subplot(gs[1, 1], sharex=ax_e)
    width = 0.8 / len(sims)
    x = np.arange(len(sk))
    t_end = 0.0
    peaks_err: list[float] = []
    for k, info in enumerate(sims):
        log = info.log
        if log.tau_applied is None or log.thrust_applied is None:
            raise CannotDrawError(f"log {info.source}: no applied joint torque or thrust channel")
        color = CONTROLLER_COLORS.get(info.controller, PALETTE[(k + 3) % len(PALETTE)])
        label = info.controller + (" (incomplete)" if not log.complete else "")
        idx = sample_index(log.n_steps)
        t = log.t[idx]
        t_end = max(t_end, float(log.t[-1]))
        err = 1e3 * np.linalg.norm(log.ee_pos - log.ee_pos_target, axis=1)
        peaks_err.append(float(np.max(err)))
        ax_e.plot(t, err[idx], color=color, label=f"{label} (max {np.max(err):.3g} mm)")
        peaks = np.max(np.abs(log.tau_applied[:, sk]), axis=0)
        ax_b.bar(x + (k - (len(sims) - 1) / 2) * width, peaks, width, color=color, label=label)
        ax_l.plot(t, np.max(log.thrust_applied[idx], axis=1), color=color, label=label)
        for ax in (ax_e, ax_l):
            _mark_incomplete(ax, log, color)
    planned_end = task_end(sims[0])
    if planned_end is not None and any(not s.log.complete for s in sims):
        t_end = max(t_end, planned_end)
    _time_series_axes(ax_e, "‖p − p_target‖ [mm]", first, title="(a) end-effector error")
    ax_e.set_xlim(0.0, t_end if t_end > 0 else 1.0)
    positive = [p for p in peaks_err if p > 0]
    if positive and max(positive) > 20 * min(positive):
        ax_e.set_yscale("log")
        ax_e.set_ylim(bottom=max(min(positive) * 1e-2, 1e-4))
        ax_e.set_ylabel("‖p − p_target‖ [mm] (log)")
    else:
        ax_e.set_ylim(bottom=0.0)
    ax_e.legend(loc="lower right", ncol=len(sims))
    ax_b.set_xticks(x, names, rotation=30, ha="right", fontsize=6.5)
    ax_b.set_ylabel("peak |τ| [N·m]")
    ax_b.set_title("(b) peak applied torque", loc="left")
    ax_b.grid(axis="x", visible=False)
    for name, values in (
        ("peak", first.meta.torque_peak[sk]),
        ("rated", first.meta.torque_rated[sk]),
    ):
        _limit_lines(ax_b, values, _limit_label(name, values, "N·m"))
    _time_series_axes(ax_l, "largest λ [N]", first, title="(c) largest applied thrust")
    ax_l.set_xlim(0.0, t_end if t_end > 0 else 1.0)
    _thrust_limits(ax_l, first)


# ------------------------------------------------------------------------------------------
# dispatch

#: Drawing function and size ``(width, height)`` [in] of each figure kind.
_DRAW: dict[str, Callable[[FigureBase, PlannedFigure, DrawContext], None]] = {
    "fig5": draw_fig5,
    "fig6": draw_fig6,
    "fig7": draw_fig7,
    "fig8": draw_fig8,
    "fig9": draw_fig9,
    "baselines": draw_baselines,
}


def figure_size(planned: PlannedFigure) -> tuple[float, float]:
    """Width and height [in] of a figure (without caption)."""
    kind = planned.kind
    if kind == "fig5":
        rows = max(1, math.ceil(len(moving_joints(planned.logs[0].log)) / 3))
        return FIG_WIDTH, 3.1 + 1.75 * rows
    if kind == "fig6":
        return FIG_WIDTH, 1.45 * len(planned.logs) + 1.3
    if kind == "fig7":
        return FIG_WIDTH, 5.4
    if kind == "fig8":
        return FIG_WIDTH, 3.3
    if kind == "fig9":
        return FIG_WIDTH, 5.6
    return FIG_WIDTH, 5.4


def _caption_lines(planned: PlannedFigure, width: int = 125) -> list[str]:
    """Title and caption wrapped for the bottom of a PDF page."""
    spec = planned.spec
    number = spec.key.replace("fig", "Fig. ") if spec.key.startswith("fig") else spec.key
    return textwrap.wrap(f"{number}: {spec.title}. {spec.caption}", width)


@dataclass
class DrawnFigure:
    """A drawn figure; with a caption, ``caption`` is the bottom subfigure holding it.

    Attributes:
        planned: what was drawn.
        figure: the matplotlib figure.
        caption: subfigure with the wrapped title and caption (PDF pages), or ``None``.
        body_fraction: fraction of the figure height above the caption (1 without caption).
    """

    planned: PlannedFigure
    figure: Figure
    caption: SubFigure | None = None
    body_fraction: float = 1.0


def make_figure(planned: PlannedFigure, ctx: DrawContext, *, caption: bool = False) -> DrawnFigure:
    """Draw ``planned`` on a new figure (call inside :func:`report_style`).

    Args:
        planned: the figure to draw.
        ctx: shared caches; panels skipped while drawing are recorded in ``ctx.skipped``.
        caption: add the title and caption below the figure (PDF pages).

    Raises:
        CannotDrawError: the figure's logs lack what it needs.
    """
    if planned.kind not in _DRAW:
        raise CannotDrawError(f"unknown figure kind {planned.kind!r}")
    width, height = figure_size(planned)
    lines = _caption_lines(planned) if caption else []
    cap_h = 0.15 * len(lines) + 0.2 if lines else 0.0
    fig = Figure(figsize=(width, height + cap_h), layout="constrained")
    if not lines:
        _DRAW[planned.kind](fig, planned, ctx)
        _freeze_layout(fig)
        return DrawnFigure(planned, fig)
    subs = cast(np.ndarray, fig.subfigures(2, 1, height_ratios=[height, cap_h], hspace=0.0))
    body, foot = subs[0], subs[1]
    foot.text(0.012, 0.92, "\n".join(lines), va="top", ha="left", fontsize=7.5)
    _DRAW[planned.kind](body, planned, ctx)
    _freeze_layout(fig)
    return DrawnFigure(planned, fig, foot, height / (height + cap_h))


def _freeze_layout(fig: Figure) -> None:
    """Run the constrained layout once, then drop the engine.

    ``savefig`` with a layout engine draws the figure twice and lays it out each time; with
    the positions fixed up front every output format (PDF page, SVG, PNG) is a single draw.
    """
    from matplotlib.ticker import MaxNLocator

    for ax in fig.get_axes():
        for axis in (ax.xaxis, ax.yaxis):
            locator = axis.get_major_locator()
            if type(locator).__name__ == "AutoLocator" and isinstance(locator, MaxNLocator):
                locator.set_params(nbins=TICK_BINS)
    engine = fig.get_layout_engine()
    if engine is not None:
        engine.execute(fig)
        fig.set_layout_engine(None)
