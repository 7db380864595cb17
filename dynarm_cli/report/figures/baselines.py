"""The controllers compared: end-effector error, peak torque and largest thrust overlaid."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import FigureBase

from dynarm_cli.report.figures.axes import (
    mark_incomplete,
    thrust_limits,
    time_series_axes,
    torque_limits,
)
from dynarm_cli.report.figures.context import CannotDrawError, DrawContext
from dynarm_cli.report.figures.margins import fixed_grid
from dynarm_cli.report.figures.style import PALETTE
from dynarm_cli.report.figures.views import relevant_columns, sample_index, skeleton_index, task_end
from dynarm_cli.report.select import PlannedFigure

#: Colours of the controllers in the baselines figure.
CONTROLLER_COLORS = {"integrated": "#0072B2", "separated": "#D55E00", "quasi_static": "#009E73"}
#: Line style and width of each controller's lines: curves that coincide stay distinguishable
#: (a wide solid line under a narrower dashed or dotted one).
CONTROLLER_LINES: dict[str, tuple[str, float]] = {
    "integrated": ("-", 2.4),
    "separated": ("--", 1.3),
    "quasi_static": (":", 1.5),
}
#: Two error curves closer than this share of their peak are said to coincide.
COINCIDE_SHARE = 0.02


def _coincide_note(errors: dict[str, np.ndarray], name: str) -> str:
    """``"; ≈ integrated (within 0.004 mm)"`` when ``name``'s error curve lies on an earlier
    controller's, else ``""``."""
    mine = errors[name]
    for other, theirs in errors.items():
        if other == name:
            return ""
        if theirs.shape != mine.shape:
            continue
        gap = float(np.nanmax(np.abs(theirs - mine)))
        if gap <= COINCIDE_SHARE * float(np.nanmax(np.abs(theirs))):
            return f"; ≈ {other} (within {gap:.2g} mm)"
    return ""


def draw_baselines(parent: FigureBase, planned: PlannedFigure, ctx: DrawContext) -> None:
    """Controllers overlaid: ee error, peak applied torque per joint, largest applied thrust."""
    sims = planned.logs
    first = sims[0].log
    sk, _ = relevant_columns(
        [s.log.tau_applied for s in sims if s.log.tau_applied is not None], skeleton_index(first)
    )
    names = [first.meta.joint_names[j] for j in sk]
    # Fixed margins; the bottom one holds the joint names, rotated 30° under panel (b).
    bottom = max(0.51, 0.24 + 0.0225 * max((len(n) for n in names), default=0))
    gs, row = fixed_grid(parent, [1.0, 1.15], 2, (0.57, 0.12, 0.23, bottom), 0.49, [0.64])
    ax_e = parent.add_subplot(gs[row[0], :])
    ax_b = parent.add_subplot(gs[row[1], 0])
    ax_l = parent.add_subplot(gs[row[1], 1], sharex=ax_e)
    width = 0.8 / len(sims)
    x = np.arange(len(sk))
    t_end = 0.0
    peaks_err: list[float] = []
    errors = {
        info.controller: 1e3 * np.linalg.norm(info.log.ee_pos - info.log.ee_pos_target, axis=1)
        for info in sims
    }
    for k, info in enumerate(sims):
        log = info.log
        if log.tau_applied is None or log.thrust_applied is None:
            raise CannotDrawError(f"log {info.source}: no applied joint torque or thrust channel")
        color = CONTROLLER_COLORS.get(info.controller, PALETTE[(k + 3) % len(PALETTE)])
        label = info.controller + (" (incomplete)" if not log.complete else "")
        idx = sample_index(log.n_steps)
        t = log.t[idx]
        t_end = max(t_end, float(log.t[-1]))
        err = errors[info.controller]
        peaks_err.append(float(np.max(err)))
        ls, lw = CONTROLLER_LINES.get(info.controller, ("-.", 1.2))
        note = _coincide_note(errors, info.controller)
        ax_e.plot(
            t,
            err[idx],
            color=color,
            ls=ls,
            lw=lw,
            label=f"{label} (max {np.max(err):.3g} mm{note})",
        )
        peaks = np.max(np.abs(log.tau_applied[:, sk]), axis=0)
        ax_b.bar(x + (k - (len(sims) - 1) / 2) * width, peaks, width, color=color, label=label)
        ax_l.plot(
            t, np.max(log.thrust_applied[idx], axis=1), color=color, ls=ls, lw=lw, label=label
        )
        for ax in (ax_e, ax_l):
            mark_incomplete(ax, log, color)
    planned_end = task_end(sims[0])
    if planned_end is not None and any(not s.log.complete for s in sims):
        t_end = max(t_end, planned_end)
    time_series_axes(ax_e, "‖p − p_target‖ [mm]", first, title="(a) end-effector error")
    ax_e.set_xlim(0.0, t_end if t_end > 0 else 1.0)
    positive = [p for p in peaks_err if p > 0]
    if positive and max(positive) > 20 * min(positive):
        ax_e.set_yscale("log")
        ax_e.set_ylim(bottom=max(min(positive) * 1e-2, 1e-4))
        ax_e.set_ylabel("‖p − p_target‖ [mm] (log)")
    else:
        ax_e.set_ylim(bottom=0.0)
    coincide = any(_coincide_note(errors, s.controller) for s in sims)
    ax_e.legend(loc="lower right", ncol=1 if coincide else len(sims))
    ax_b.set_xticks(x, names, rotation=30, ha="right", fontsize=6.5)
    ax_b.set_ylabel("peak |τ| [N·m]")
    ax_b.set_title("(b) peak applied torque", loc="left")
    ax_b.grid(axis="x", visible=False)
    torque_limits(ax_b, first, sk, symmetric=False)
    ax_b.legend(loc="upper left", fontsize=6.5)
    time_series_axes(ax_l, "largest λ [N]", first, title="(c) largest applied thrust")
    ax_l.set_xlim(0.0, t_end if t_end > 0 else 1.0)
    thrust_limits(ax_l, first)
