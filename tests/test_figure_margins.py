"""Fixed-margin grids of the report figures (report/figures/margins.py)."""

from __future__ import annotations

import pytest
from matplotlib.figure import Figure
from matplotlib.layout_engine import ConstrainedLayoutEngine
from matplotlib.lines import Line2D

from dynarm_cli.report.figures.axes import figure_legend
from dynarm_cli.report.figures.margins import fixed_grid, legend_margin, legend_rows


def test_fixed_grid_places_panels_at_the_margins_and_gaps_in_inches() -> None:
    fig = Figure(figsize=(6.0, 5.0), layout="constrained")
    gs, rows = fixed_grid(fig, [2.0, 1.0], 2, (0.5, 0.25, 0.2, 0.4), 0.6, [0.7])
    assert not isinstance(fig.get_layout_engine(), ConstrainedLayoutEngine)
    top = fig.add_subplot(gs[rows[0], 0])
    low = fig.add_subplot(gs[rows[1], 1])
    x0, y0, x1, y1 = top.get_position().extents
    assert x0 * 6.0 == pytest.approx(0.5)
    assert (1.0 - y1) * 5.0 == pytest.approx(0.2)
    lx0, ly0, lx1, ly1 = low.get_position().extents
    assert (1.0 - lx1) * 6.0 == pytest.approx(0.25)
    assert ly0 * 5.0 == pytest.approx(0.4)
    assert (lx0 - x1) * 6.0 == pytest.approx(0.6)
    assert (y0 - ly1) * 5.0 == pytest.approx(0.7)
    # panel heights 2:1 in what is left after margins and gap: 5 - 0.6 - 0.7 = 3.7 in
    assert (y1 - y0) * 5.0 == pytest.approx(3.7 * 2 / 3)


def test_fixed_grid_needs_one_gap_between_each_two_rows() -> None:
    with pytest.raises(ValueError, match="3 rows need 2 gaps, got 1"):
        fixed_grid(Figure(), [1.0, 1.0, 1.0], 1, (0.1, 0.1, 0.1, 0.1), 0.1, [0.2])


@pytest.mark.parametrize("n", [1, 5, 7, 8, 9, 12, 13, 20])
def test_legend_rows_is_the_rows_figure_legend_draws(n: int) -> None:
    fig = Figure()
    handles = [Line2D([], [], label=f"h{k}") for k in range(n)]
    figure_legend(fig, handles, ncol=6)
    cols = fig.legends[0]._ncols
    assert legend_rows(n, 6) == -(-n // cols)


def test_legend_margin_grows_with_legend_rows_and_note() -> None:
    one = legend_margin(6, 6, False)
    assert legend_margin(14, 6, False) == pytest.approx(one + 2 * 0.165)
    assert legend_margin(6, 6, True) == pytest.approx(one + 0.15)
