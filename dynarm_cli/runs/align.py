"""Resampling of every logged signal onto one time grid.

The grid is either the stamps of one reference topic (by default the fastest header-stamped
control topic, for the authors' system ``debug/id_debug/torque``) or a uniform grid at a user rate
spanning that topic. Each column is then resampled by the method of its quantity:

* ``linear``: linear interpolation between the two neighbouring samples (continuous signals:
  measured joint states, end-effector targets, ground truth). Within
  :data:`EDGE_PERIODS` source periods before the first / after the last sample the edge value is
  held; further out, and inside a gap longer than :data:`GAP_PERIODS` source periods (dropped
  messages), the value is NaN.
* ``hold``: zero-order hold, the latest sample at or before the grid time (commands, per-cycle
  controller outputs, booleans). Before the first sample the value is NaN, except within
  :data:`EDGE_PERIODS` source periods, where the first sample is used.

A grid time equal to a sample time gets that sample's exact value with either method.
Times are int64 nanoseconds; interpolation runs in float64 seconds relative to the grid start.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Edge tolerance in source sampling periods (median spacing).
EDGE_PERIODS = 1.5
#: A spacing longer than this many median periods is a gap: no interpolation across it.
GAP_PERIODS = 10.0
_NS = 1_000_000_000


@dataclass(frozen=True)
class Series:
    """Raw samples of one column.

    Attributes:
        t_ns: sample times [ns], strictly increasing int64.
        values: float64 values, one per sample.
    """

    t_ns: np.ndarray
    values: np.ndarray

    @property
    def size(self) -> int:
        """Number of samples."""
        return int(self.t_ns.size)

    def period_ns(self) -> float:
        """Median sample spacing [ns] (0 for fewer than two samples)."""
        if self.t_ns.size < 2:
            return 0.0
        return float(np.median(np.diff(self.t_ns)))


def make_series(t_ns: np.ndarray, values: np.ndarray) -> Series:
    """Sorted series with one sample per time (the last one wins at equal times)."""
    t = np.asarray(t_ns, dtype=np.int64)
    v = np.asarray(values, dtype=np.float64)
    order = np.argsort(t, kind="stable")
    t, v = t[order], v[order]
    if t.size > 1:
        keep = np.ones(t.size, dtype=bool)
        keep[:-1] = t[1:] != t[:-1]
        t, v = t[keep], v[keep]
    return Series(t_ns=t, values=v)


def uniform_grid(start_ns: int, end_ns: int, rate_hz: float) -> np.ndarray:
    """Times ``start + k / rate`` up to ``end`` inclusive [ns].

    Raises:
        ValueError: non-positive rate.
    """
    if not rate_hz > 0.0:
        raise ValueError(f"rate must be > 0 Hz, got {rate_hz!r}")
    n = int(np.floor((end_ns - start_ns) * rate_hz / _NS + 1e-9)) + 1
    return start_ns + np.round(np.arange(max(n, 1)) * (_NS / rate_hz)).astype(np.int64)


def resample(series: Series, grid_ns: np.ndarray, method: str) -> np.ndarray:
    """Values of ``series`` on ``grid_ns`` by ``method`` (``"linear"`` or ``"hold"``).

    Returns:
        float64 array of ``grid_ns.size`` values, NaN where the method defines none (see the
        module docstring).

    Raises:
        ValueError: unknown method.
    """
    grid = np.asarray(grid_ns, dtype=np.int64)
    out = np.full(grid.size, np.nan)
    if series.size == 0 or grid.size == 0:
        return out
    t, v = series.t_ns, series.values
    period = series.period_ns()
    edge = EDGE_PERIODS * period
    if method == "hold":
        idx = np.searchsorted(t, grid, side="right") - 1
        ok = idx >= 0
        out[ok] = v[idx[ok]]
        early = (~ok) & (t[0] - grid <= edge)
        out[early] = v[0]
        return out
    if method != "linear":
        raise ValueError(f"unknown resampling method {method!r} (allowed: linear, hold)")
    if series.size == 1:
        near = np.abs(grid - t[0]) <= edge
        out[near] = v[0]
        return out
    t0 = int(grid[0])
    ts = (t - t0) / _NS
    gs = (grid - t0) / _NS
    out = np.interp(gs, ts, v, left=np.nan, right=np.nan)
    before = (grid < t[0]) & (t[0] - grid <= edge)
    after = (grid > t[-1]) & (grid - t[-1] <= edge)
    out[before] = v[0]
    out[after] = v[-1]
    if period > 0.0:
        gaps = np.flatnonzero(np.diff(t) > GAP_PERIODS * period)
        for g in gaps:
            inside = (grid > t[g]) & (grid < t[g + 1])
            out[inside] = np.nan
    return out


def describe_method(method: str) -> str:
    """One-line description of a resampling method, for provenance."""
    if method == "linear":
        return (
            f"linear interpolation (edge value held within {EDGE_PERIODS:g} source periods; NaN "
            f"beyond and across gaps > {GAP_PERIODS:g} periods)"
        )
    if method == "hold":
        return "zero-order hold (latest sample at or before the grid time)"
    return method
