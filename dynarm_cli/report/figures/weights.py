"""Fig. 6: the weight cases (thrust, joint torque and moment by thrust per case)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import FigureBase
from matplotlib.lines import Line2D

from dynarm_cli.report.figures.axes import (
    column_lines,
    data_view,
    figure_legend,
    off_scale_note,
    omitted_note,
    thrust_limits,
    time_series_axes,
    torque_limits,
)
from dynarm_cli.report.figures.context import DrawContext
from dynarm_cli.report.figures.margins import fixed_grid, legend_margin
from dynarm_cli.report.figures.style import colors, rotor_colors
from dynarm_cli.report.figures.views import relevant_columns, sample_index, skeleton_index
from dynarm_cli.report.select import PlannedFigure


def draw_fig6(parent: FigureBase, planned: PlannedFigure, ctx: DrawContext) -> None:
    """Fig. 6: rows = weight cases; columns = thrust, joint torque, thrust moment Bλ."""
    rows = planned.logs
    # Thrust and Bλ share their column's scale (the cases compare directly); each torque panel
    # has its own, or the small torques of cases C and D would be flat lines at zero.
    first = rows[0].log
    meta = first.meta
    # Fixed margins: the bold two-line row labels on the left, the legend of the rotors and
    # joints (one entry each, rows as :func:`figure_legend` wraps them) with its note below.
    sk, dropped = relevant_columns(
        [a for r in rows for a in (r.log.tau, r.log.tau_by_thrust)], skeleton_index(first)
    )
    bottom = legend_margin(meta.nr + len(sk), 6, bool(dropped))
    gs, grid_row = fixed_grid(
        parent, [1.0] * len(rows), 3, (0.61, 0.12, 0.23, bottom), 0.62, [0.22] * (len(rows) - 1)
    )
    axes = np.empty((len(rows), 3), dtype=object)
    for r in range(len(rows)):
        for c in range(3):
            share_y = axes[0, c] if r and c != 1 else None
            ax = parent.add_subplot(gs[grid_row[r], c], sharex=axes[0, 0], sharey=share_y)
            if r < len(rows) - 1:
                ax.tick_params(axis="x", labelbottom=False)
            axes[r, c] = ax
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
        h_rotors = column_lines(ax_l, t, log.thrust[idx], log.meta.rotor_names, r_colors)
        thrust_limits(ax_l, log)
        h_joints = column_lines(ax_tau, t, log.tau[idx][:, sk], sk_names, j_colors)
        off = torque_limits(ax_tau, log, sk, view=data_view(ax_tau, h_joints))
        off_scale_note(ax_tau, off)
        column_lines(ax_b, t, log.tau_by_thrust[idx][:, sk], sk_names, j_colors)
        last = r == len(rows) - 1
        row = f"case {info.case}, {info.w2_text}" if info.case else info.w2_text
        time_series_axes(ax_l, f"{row}\nλ [N]", log, xlabel=last)
        time_series_axes(ax_tau, "τ [N·m]", log, xlabel=last)
        time_series_axes(ax_b, "Bλ [N·m]", log, xlabel=last)
        ax_l.yaxis.label.set_fontweight("bold")
        if r == 0:
            handles = h_rotors + h_joints
            for ax, title in zip(axes[0], titles, strict=True):
                ax.set_title(title)
    note = omitted_note([meta.joint_names[j] for j in dropped], "|τ| and |Bλ|")
    figure_legend(parent, handles, ncol=6, title=note)
