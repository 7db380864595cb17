"""A report figure on its canvas: size, caption, one layout pass, drawn by kind."""

from __future__ import annotations

import math
import textwrap
from collections.abc import Callable
from dataclasses import dataclass
from typing import cast

import numpy as np
from matplotlib.figure import Figure, FigureBase, SubFigure

from dynarm_cli.report.figures.baselines import draw_baselines
from dynarm_cli.report.figures.context import CannotDrawError, DrawContext
from dynarm_cli.report.figures.flight import FLIGHT_DRAW, flight_figure_size
from dynarm_cli.report.figures.motion import draw_fig5, moving_joints
from dynarm_cli.report.figures.robot_run import (
    draw_robot_actuators,
    draw_robot_id_check,
    draw_robot_solve_time,
    draw_robot_topics,
    draw_robot_tracking,
)
from dynarm_cli.report.figures.tracking import draw_fig7, draw_fig8, draw_fig9
from dynarm_cli.report.figures.weights import draw_fig6
from dynarm_cli.report.select import PlannedFigure

#: Figure width [in] (a two-column paper's text width).
FIG_WIDTH = 7.2
#: Decimals of the frozen axes positions (figure fractions).
LAYOUT_DIGITS = 7
#: Most tick intervals per axis (fewer, larger tick labels lay out and draw faster).
TICK_BINS = 5


#: Drawing function and size ``(width, height)`` [in] of each figure kind.
_DRAW: dict[str, Callable[[FigureBase, PlannedFigure, DrawContext], None]] = {
    "fig5": draw_fig5,
    "fig6": draw_fig6,
    "fig7": draw_fig7,
    "fig8": draw_fig8,
    "fig9": draw_fig9,
    "baselines": draw_baselines,
    "robot-tracking": draw_robot_tracking,
    "robot-actuators": draw_robot_actuators,
    "robot-id-check": draw_robot_id_check,
    "robot-solve-time": draw_robot_solve_time,
    "robot-topics": draw_robot_topics,
    **FLIGHT_DRAW,
}
#: Height [in] of the figure kinds of fixed size.
_HEIGHTS: dict[str, float] = {
    "fig7": 5.2,
    "fig8": 3.6,
    "fig9": 5.6,
    "robot-tracking": 5.4,
    "robot-actuators": 3.6,
    "robot-id-check": 3.4,
    "robot-solve-time": 2.8,
    "robot-topics": 5.6,
}


def figure_size(planned: PlannedFigure) -> tuple[float, float]:
    """Width and height [in] of a figure (without caption)."""
    kind = planned.kind
    if kind == "fig5":
        rows = max(1, math.ceil(len(moving_joints(planned.logs[0].log)) / 3))
        return FIG_WIDTH, 3.1 + 1.75 * rows
    if kind == "fig6":
        return FIG_WIDTH, 1.45 * len(planned.logs) + 1.3
    if kind in FLIGHT_DRAW:
        return flight_figure_size(planned, FIG_WIDTH)
    return FIG_WIDTH, _HEIGHTS.get(kind, 5.4)


def _caption_lines(planned: PlannedFigure, width: int = 125) -> list[str]:
    """Title and caption wrapped for the bottom of a PDF page."""
    spec = planned.spec
    number = spec.number or spec.key
    return textwrap.wrap(f"{number}: {spec.title}. {spec.caption}", width)


@dataclass
class DrawnFigure:
    """A drawn figure; with a caption, ``caption`` is the bottom subfigure holding it.

    Attributes:
        planned: what was drawn.
        figure: the matplotlib figure.
        caption: subfigure with the wrapped title and caption (PDF pages), or ``None``.
        body_fraction: fraction of the figure height above the caption (1 without caption).
        svg: its HTML markup once rendered (:func:`~dynarm_cli.report.html_page.figure_svg`).
    """

    planned: PlannedFigure
    figure: Figure
    caption: SubFigure | None = None
    body_fraction: float = 1.0
    svg: str | None = None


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

    engine = fig.get_layout_engine()
    for ax in fig.get_axes():
        for axis in (ax.xaxis, ax.yaxis):
            locator = axis.get_major_locator()
            if type(locator).__name__ == "AutoLocator" and isinstance(locator, MaxNLocator):
                locator.set_params(nbins=TICK_BINS)
        if ax.name != "3d" and not ax.get_title(loc="center"):
            # No report panel has tick labels on top: its titles are pinned at the top edge
            # (where matplotlib puts them then) instead of placed above measured tick labels
            # at every save (an explicit ``y`` of the empty centre title pins all three).
            ax.set_title("", loc="center", y=1.0)
    if engine is not None:
        engine.execute(fig)
        fig.set_layout_engine(None)
    # The layout solver's positions can differ in the 12th digit between two builds in one
    # process; the PDF prints 10 decimals of a point. Rounded positions make the pages the same.
    # (+ 0.0 turns a rounded -0.0 into 0.0, which the PDF prints as "0", not "-0".)
    for ax in fig.get_axes():
        x0, y0, w, h = (round(float(v), LAYOUT_DIGITS) + 0.0 for v in ax.get_position().bounds)
        ax.set_position((x0, y0, w, h))
    for sub in fig.subfigs:
        box = sub.bbox_relative
        box.set_points(np.round(box.get_points(), LAYOUT_DIGITS) + 0.0)
