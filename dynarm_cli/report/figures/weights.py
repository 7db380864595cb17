"""Fig. 6: the weight cases (thrust, joint torque and moment by thrust per case)."""

from __future__ import annotations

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
from dynarm_cli.report.figures.style import colors, rotor_colors
from dynarm_cli.report.figures.views import relevant_columns, sample_index, skeleton_index
from dynarm_cli.report.select import PlannedFigure


def draw_fig6(parent: FigureBase, planned: PlannedFigure, ctx: DrawContext) -> None:
    """Fig. 6: rows = weight cases; columns = thrust, joint torque, thrust moment Bλ."""
    rows = planned.logs
    # Thrust and Bλ share their column's scale (the cases compare directly); each torque panel
    # has its own, or the small torques of cases C and D would be flat lines at zero.
    axes = parent.subplots(len(rows), 3, sharex=True, squeeze=False)
    for r in range(1, len(rows)):
        axes[r, 0].sharey(axes[0, 0])
        axes[r, 2].sharey(axes[0, 2])
    first = rows[0].log
    meta = first.meta
    sk, dropped = relevant_columns(
        [a for r in rows for a in (r.log.tau, r.log.tau_by_thrust)], skeleton_index(first)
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
