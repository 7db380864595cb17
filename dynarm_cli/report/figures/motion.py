"""Fig. 5: the planned motion (robot snapshots, end effector, the moving joints)."""

from __future__ import annotations

import math
import textwrap

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.cm import ScalarMappable
from matplotlib.collections import LineCollection
from matplotlib.colors import Colormap, ListedColormap, Normalize
from matplotlib.figure import FigureBase
from matplotlib.lines import Line2D

from dynarm_cli.log.records import LogData
from dynarm_cli.report.figures.axes import (
    TARGET_STYLE,
    headroom,
    plane_labels,
    pos_vel_axes,
    time_series_axes,
)
from dynarm_cli.report.figures.context import DrawContext
from dynarm_cli.report.figures.margins import fixed_grid
from dynarm_cli.report.figures.style import INCOMPLETE_COLOR, PALETTE
from dynarm_cli.report.figures.views import (
    AXIS_NAMES,
    main_axis,
    sample_index,
    skeleton_index,
    view_plane,
)
from dynarm_cli.report.kinematics import Snapshot
from dynarm_cli.report.select import LogInfo, PlannedFigure

#: A skeleton joint "moves" (gets a Fig. 5 panel) when its angle range exceeds this [rad].
MOVING_JOINT_RANGE = 0.05


def moving_joints(log: LogData, threshold: float = MOVING_JOINT_RANGE) -> list[int]:
    """Skeleton joints whose angle range exceeds ``threshold`` [rad] (at least the widest one)."""
    idx = skeleton_index(log)
    if not idx or not log.n_steps:
        return []
    ranges = np.ptp(log.q[:, idx], axis=0)
    moving = [j for j, r in zip(idx, ranges, strict=True) if r > threshold]
    return moving or [idx[int(np.argmax(ranges))]]


def _faded_cmap(name: str = "Blues", lo: float = 0.35) -> Colormap:
    """``name`` without its palest part (early snapshots stay visible)."""
    base = matplotlib.colormaps[name]
    return ListedColormap(base(np.linspace(lo, 1.0, 256)), name=f"{name}_faded")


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
    out_of_view = False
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
        # A thrust axis (nearly) normal to the view: the rotor as a ring, its thrust out of view.
        normal = norms[:, 0] < 0.3
        if np.any(normal):
            ax.plot(p[normal, 0], p[normal, 1], "o", ms=4.5, mfc="none", mec="0.1", alpha=alpha,
                    zorder=5)  # fmt: skip
            out_of_view = True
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
    plane_labels(ax, plane)
    per = 0.1 / scale if scale > 0 else math.nan
    handles = [
        Line2D([], [], color=cmap(1.0), lw=2.2, marker="o", ms=3, label="links, joints"),
        Line2D([], [], color="0.1", lw=2.0, label="rotor"),
        Line2D([], [], color=PALETTE[1], lw=1.2, label=f"thrust λ ({per:.3g} N per 0.1 m)"),
        Line2D([], [], color="0.3", lw=0.9, ls="--", label="end-effector path"),
    ]
    ax.legend(handles=handles, loc="best", fontsize=6.5)
    if out_of_view:
        ax.text(
            0.99, 0.02, "○ rotor whose thrust axis is normal to this view (arrow out of view)",
            transform=ax.transAxes, ha="right", va="bottom", fontsize=6.0, color="0.3",
        )  # fmt: skip
    sm = ScalarMappable(norm=norm, cmap=cmap)
    # The colour bar sits on the panel's right edge (an inset), not at the edge of its slot.
    cax = ax.inset_axes((1.015, 0.08, 0.022, 0.84))
    parent.colorbar(sm, cax=cax, label="snapshot time [s]")


def _draw_ee_path_only(ax: Axes, info: LogInfo, reason: str) -> None:
    """Fig. 5(1) without a robot model: the planned and target end-effector paths."""
    log = info.log
    plane = view_plane(np.concatenate([log.ee_pos, log.ee_pos_target]))
    a, b = plane
    ax.plot(log.ee_pos_target[:, a], log.ee_pos_target[:, b], "--", color="0.3", label="target")
    ax.plot(log.ee_pos[:, a], log.ee_pos[:, b], color=PALETTE[0], label="planned")
    ax.plot(log.ee_pos[0, a], log.ee_pos[0, b], "o", color=PALETTE[0], ms=4)
    plane_labels(ax, plane)
    ax.legend(loc="best", fontsize=6.5)
    ax.text(
        0.01,
        0.02,
        "\n".join(textwrap.wrap(f"robot snapshots skipped: {reason}", 60)),
        transform=ax.transAxes,
        fontsize=6.5,
        color=INCOMPLETE_COLOR,
        va="bottom",
    )


def draw_fig5(parent: FigureBase, planned: PlannedFigure, ctx: DrawContext) -> None:
    """Fig. 5: (1) snapshots, (2) end-effector position/velocity, (3)– moving joints."""
    info = planned.logs[0]
    log = info.log
    joints = moving_joints(log)
    ncols = 3
    rows = max(1, math.ceil(len(joints) / ncols))
    # Fixed margins: the twin axes' labels between the columns, the time label under row (1).
    gs, row = fixed_grid(
        parent,
        [2.0] + [1.0] * rows,
        ncols,
        (0.55, 0.55, 0.23, 0.42),
        1.11,
        [0.63] + [0.31] * (rows - 1),
    )
    # Panel (1) leaves 0.1 in of its slot for the colour bar's label next to panel (2).
    slot = gs[row[0], :2].subgridspec(1, 2, width_ratios=[0.97, 0.03], wspace=0.0)
    ax1 = parent.add_subplot(slot[0, 0])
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
    axis = main_axis(log.ee_pos_target)
    name = AXIS_NAMES[axis]
    ax2 = parent.add_subplot(gs[row[0], 2])
    # The target is a thick pale band under the thin planned line: both stay visible where the
    # plan follows the target exactly.
    twin = pos_vel_axes(
        ax2,
        t,
        [(log.ee_pos_target[idx, axis], TARGET_STYLE), (log.ee_pos[idx, axis], "-")],
        [(log.ee_vel_target[idx, axis], TARGET_STYLE), (log.ee_vel[idx, axis], "-")],
        f"position {name} [m]",
        f"velocity v{name} [m/s]",
    )
    time_series_axes(ax2, f"position {name} [m]", log, title=f"(2) end effector, {name}")
    headroom(ax2, twin, fraction=0.28)
    ax2.legend(
        handles=[
            Line2D([], [], color="0.35", lw=3.2, alpha=0.35, label="target"),
            Line2D([], [], color="0.2", lw=1.1, label="planned"),
        ],
        loc="upper left",
        ncol=2,
        fontsize=6.5,
    )
    first_joint_ax: Axes | None = None
    for k, j in enumerate(joints):
        ax = parent.add_subplot(gs[row[1 + k // ncols], k % ncols], sharex=first_joint_ax)
        first_joint_ax = first_joint_ax or ax
        # Only the lowest panel of each column labels the (shared) time axis.
        bottom = k + ncols >= len(joints)
        pos_vel_axes(
            ax,
            t,
            [(log.q[idx, j], "-")],
            [(log.qd[idx, j], "-")],
            "angle q [rad]",
            "velocity q̇ [rad/s]",
        )
        time_series_axes(
            ax, "angle q [rad]", log, xlabel=bottom, title=f"({3 + k}) {log.meta.joint_names[j]}"
        )
        if not bottom:
            ax.tick_params(axis="x", labelbottom=False)
