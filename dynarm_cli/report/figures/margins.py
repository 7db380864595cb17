"""Panels at fixed margins: grids laid out in inches, with no layout engine.

The constrained layout solver measures every tick label of every panel, most of a figure's
drawing time; a figure built with :func:`fixed_grid` lays itself out (its margins fit the tick
labels, axis labels and legends it draws) and
:func:`~dynarm_cli.report.figures.layout.make_figure` then only rounds its positions.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from matplotlib.figure import Figure, FigureBase, SubFigure
from matplotlib.gridspec import GridSpec


def fixed_grid(
    parent: FigureBase,
    heights: Sequence[float],
    ncols: int,
    margins: tuple[float, float, float, float],
    col_gap: float,
    row_gaps: Sequence[float],
) -> tuple[GridSpec, list[int]]:
    """A grid of ``len(heights)`` panel rows and ``ncols`` columns at fixed positions.

    Args:
        parent: the figure or subfigure to lay out (its layout engine is turned off).
        heights: relative heights of the panel rows.
        ncols: number of columns.
        margins: left, right, top, bottom margins [in].
        col_gap: gap between columns [in].
        row_gaps: gap [in] below each panel row but the last (``len(heights) - 1`` values).

    Returns:
        The grid spec and the grid row of each panel row (the gaps are empty rows between).
    """
    if len(row_gaps) != len(heights) - 1:
        raise ValueError(f"{len(heights)} rows need {len(heights) - 1} gaps, got {len(row_gaps)}")
    fig = parent.figure
    if isinstance(fig, Figure) and fig.get_layout_engine() is not None:
        fig.set_layout_engine("none")
    assert isinstance(parent, (Figure, SubFigure))
    dpi = fig.dpi
    width, height = parent.bbox.width / dpi, parent.bbox.height / dpi
    left, right, top, bottom = margins
    axis_w = max((width - left - right - (ncols - 1) * col_gap) / ncols, 0.1)
    panels_h = max(height - top - bottom - sum(row_gaps), 0.1)
    unit = panels_h / sum(heights)
    ratios: list[float] = []
    for k, h in enumerate(heights):
        ratios.append(h * unit)
        if k < len(row_gaps):
            ratios.append(row_gaps[k])
    gs = parent.add_gridspec(
        len(ratios),
        ncols,
        left=left / width,
        right=1.0 - right / width,
        top=1.0 - top / height,
        bottom=bottom / height,
        wspace=col_gap / axis_w,
        hspace=0.0,
        height_ratios=ratios,
    )
    return gs, [2 * k for k in range(len(heights))]


def legend_rows(n: int, ncol: int) -> int:
    """Rows of a legend of ``n`` entries wrapped as
    :func:`~dynarm_cli.report.figures.axes.figure_legend` wraps them (at most ``ncol``, or
    ``ncol + 1``, a row)."""
    if n <= ncol + 1:
        return 1
    return math.ceil(n / math.ceil(n / math.ceil(n / ncol)))


def legend_margin(n: int, ncol: int, note: bool, above: float = 0.5) -> float:
    """Bottom margin [in] of a figure with :func:`~dynarm_cli.report.figures.axes.figure_legend`
    of ``n`` entries (``ncol`` a row, a title line when ``note``) under ``above`` inches of the
    lowest panels' tick and axis labels."""
    return above + 0.165 * legend_rows(n, ncol) + (0.15 if note else 0.0)
