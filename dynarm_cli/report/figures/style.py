"""Colours and the matplotlib style of every report figure."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any, cast

import matplotlib
from cycler import cycler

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
#: Rotor line colours (Paul Tol's muted scheme), ordered so the first six differ from the first
#: six joint colours (no light blue next to the joints' sky blue).
ROTOR_PALETTE: tuple[str, ...] = (
    "#332288",
    "#999933",
    "#882255",
    "#44AA99",
    "#AA4499",
    "#117733",
    "#DDCC77",
    "#CC6677",
    "#88CCEE",
)
#: Colour of the dashed limit lines and their labels.
LIMIT_COLOR = "0.35"
#: Colour of the marks of an incomplete log (and of skipped-panel notes).
INCOMPLETE_COLOR = "#C00000"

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


def colors(n: int, palette: Sequence[str] = PALETTE) -> list[str]:
    """``n`` distinct line colours (``palette`` first, then tab20)."""
    if n <= len(palette):
        return list(palette[:n])
    cmap = matplotlib.colormaps["tab20"]
    return [matplotlib.colors.to_hex(cmap(k % 20)) for k in range(n)]


def rotor_colors(n: int) -> list[str]:
    """``n`` rotor line colours."""
    return colors(n, ROTOR_PALETTE)
