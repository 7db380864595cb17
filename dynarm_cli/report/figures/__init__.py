"""The report's figures, drawn on :class:`matplotlib.figure.Figure` objects (no pyplot).

Imported lazily by :mod:`dynarm_cli.report.render`. Every figure takes its joint and rotor
counts, names and limits from the log's metadata, so it works for any robot. Time series are
downsampled to at most :data:`MAX_POINTS` points per line. Units: time [s], angles [rad],
joint velocity [rad/s], torque [N·m], thrust [N], positions [m] (errors [mm]), velocity [m/s].

One module per figure family, over shared helpers:

- :mod:`.style`: colours and :data:`STYLE`; :mod:`.views`: what of a log a panel shows;
  :mod:`.axes`: panel helpers; :mod:`.context`: :class:`DrawContext`, :class:`CannotDrawError`;
- :mod:`.motion` (Fig. 5), :mod:`.weights` (Fig. 6), :mod:`.tracking` (Fig. 7–9),
  :mod:`.baselines` (the controllers compared);
- :mod:`.layout`: :func:`make_figure`, the figure of a kind on its canvas.
"""

from __future__ import annotations

from dynarm_cli.report.figures.baselines import CONTROLLER_COLORS, draw_baselines
from dynarm_cli.report.figures.context import SNAPSHOTS, CannotDrawError, DrawContext
from dynarm_cli.report.figures.layout import (
    FIG_WIDTH,
    TICK_BINS,
    DrawnFigure,
    figure_size,
    make_figure,
)
from dynarm_cli.report.figures.motion import MOVING_JOINT_RANGE, draw_fig5, moving_joints
from dynarm_cli.report.figures.style import (
    PALETTE,
    ROTOR_PALETTE,
    STYLE,
    colors,
    report_style,
    rotor_colors,
)
from dynarm_cli.report.figures.tracking import draw_fig7, draw_fig8, draw_fig9
from dynarm_cli.report.figures.views import (
    MAX_POINTS,
    relevant_columns,
    sample_index,
    task_end,
    view_plane,
)
from dynarm_cli.report.figures.weights import draw_fig6

__all__ = [
    "CONTROLLER_COLORS",
    "FIG_WIDTH",
    "MAX_POINTS",
    "MOVING_JOINT_RANGE",
    "PALETTE",
    "ROTOR_PALETTE",
    "SNAPSHOTS",
    "STYLE",
    "TICK_BINS",
    "CannotDrawError",
    "DrawContext",
    "DrawnFigure",
    "colors",
    "draw_baselines",
    "draw_fig5",
    "draw_fig6",
    "draw_fig7",
    "draw_fig8",
    "draw_fig9",
    "figure_size",
    "make_figure",
    "moving_joints",
    "relevant_columns",
    "report_style",
    "rotor_colors",
    "sample_index",
    "task_end",
    "view_plane",
]
