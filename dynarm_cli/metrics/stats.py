"""Statistics of one series on a run's grid: max of ``|x|``, RMS, time of the max."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dynarm_cli.metrics.result import JsonResult, num


@dataclass(frozen=True)
class Stats(JsonResult):
    """``max`` of ``|x|``, ``rms``, time of the max ``t_max`` [s] and finite ``samples``."""

    max: float | None
    rms: float | None
    t_max: float | None
    samples: int


def series_stats(x: np.ndarray, t: np.ndarray | None = None) -> Stats:
    """:class:`Stats` of ``x`` (NaN samples ignored); ``t``: grid times for ``t_max`` [s]."""
    x = np.asarray(x, dtype=np.float64).reshape(-1)
    ok = np.isfinite(x)
    if not np.any(ok):
        return Stats(max=None, rms=None, t_max=None, samples=0)
    a = np.abs(np.where(ok, x, 0.0))
    i = int(np.argmax(a))
    return Stats(
        max=num(a[i]),
        rms=num(np.sqrt(np.mean(x[ok] ** 2))),
        t_max=num(t[i]) if t is not None else None,
        samples=int(np.count_nonzero(ok)),
    )
