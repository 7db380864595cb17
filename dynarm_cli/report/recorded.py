"""What only a recorded robot run has, for its figures: topic timing, raw ID solve times and the
ID consistency check (no plotting).

A bag's log view (:func:`~dynarm_cli.metrics.log_view.log_view`) is resampled onto one grid; the
recorded-run figures also need the raw message times of each topic (rates, gaps, dropouts), the
raw solve-time samples and the per-step differences of the ID check. :func:`recorded_run` takes
them from the :class:`~dynarm_cli.runs.dataset.Dataset` once per report.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from dynarm_cli.metrics.id_check import IDCheck, IDCheckSteps, id_consistency_steps
from dynarm_cli.runs.dataset import Dataset

if TYPE_CHECKING:
    from dynarm_cli.model.robot import RobotModel

_NS = 1e9
#: An interval longer than this many median periods is a gap (a dropout).
GAP_PERIODS = 1.5


@dataclass(frozen=True)
class TopicTiming:
    """Raw message times of one topic.

    Attributes:
        topic: topic name (``"/a + /b"`` when two topics fill the same quantity).
        msgtype: message type.
        t: ``(n,)`` sorted message times [s] from the start of the run's grid.
    """

    topic: str
    msgtype: str
    t: np.ndarray

    @property
    def period(self) -> float:
        """Median interval [s] (0 for fewer than two messages)."""
        return float(np.median(np.diff(self.t))) if self.t.size > 1 else 0.0

    @property
    def rate_hz(self) -> float:
        """Median rate [Hz] (0 for fewer than two messages)."""
        return 1.0 / self.period if self.period > 0 else 0.0

    def gaps(self) -> tuple[np.ndarray, np.ndarray]:
        """Start times [s] and lengths [s] of the intervals longer than :data:`GAP_PERIODS`
        median periods."""
        if self.t.size < 3 or self.period <= 0:
            return np.empty(0), np.empty(0)
        d = np.diff(self.t)
        big = d > GAP_PERIODS * self.period
        return self.t[:-1][big], d[big]


@dataclass(frozen=True)
class RecordedRun:
    """The bag-only data of one recorded robot run.

    Attributes:
        topics: raw timing of each topic that fills a quantity, in the bag's topic order.
        solve_t: times of the raw ID solve-time samples [s] from the grid start.
        solve_time_us: the raw ID solve times [µs] (empty when the bag has none).
        id_check: the ID consistency check, or ``None`` when it could not run.
        id_steps: its per-step differences, or ``None``.
        id_problem: why there is no check ("" when there is one).
    """

    topics: tuple[TopicTiming, ...]
    solve_t: np.ndarray
    solve_time_us: np.ndarray
    id_check: IDCheck | None
    id_steps: IDCheckSteps | None
    id_problem: str


def topic_timings(dataset: Dataset) -> tuple[TopicTiming, ...]:
    """Message times of every topic: the union of the raw sample times of the columns it fills
    (a quantity two topics fill is reported under both names joined)."""
    by_topics: dict[tuple[str, ...], np.ndarray] = {}
    for q in dataset.quantities.values():
        if not q.topics:
            continue
        times = [dataset.raw[c].t_ns for c in q.columns() if c in dataset.raw]
        if not times:
            continue
        merged = np.unique(np.concatenate(times))
        key = tuple(q.topics)
        by_topics[key] = np.union1d(by_topics[key], merged) if key in by_topics else merged
    out: list[TopicTiming] = []
    order = list(dataset.topics)
    for key in sorted(
        by_topics, key=lambda k: min(order.index(t) if t in order else 999 for t in k)
    ):
        types = {dataset.topics[t].msgtype for t in key if t in dataset.topics}
        t = (by_topics[key] - dataset.t0_ns) / _NS
        out.append(TopicTiming(" + ".join(key), ", ".join(sorted(types)), t.astype(np.float64)))
    return tuple(out)


def recorded_run(dataset: Dataset, robot: RobotModel | None) -> RecordedRun:
    """The :class:`RecordedRun` of a bag (the ID check needs ``robot``)."""
    solve = dataset.quantities.get("solve_time")
    solve_t = np.empty(0)
    solve_us = np.empty(0)
    if solve is not None and solve.columns()[0] in dataset.raw:
        series = dataset.raw[solve.columns()[0]]
        ok = np.isfinite(series.values)
        solve_t = (series.t_ns[ok] - dataset.t0_ns) / _NS
        solve_us = series.values[ok] * 1e6
    check: IDCheck | None = None
    steps: IDCheckSteps | None = None
    problem = ""
    if robot is None:
        problem = "no robot model given (--robot): the ID cannot be re-solved"
    else:
        check, steps = id_consistency_steps(dataset, robot)
        if check.skipped:
            problem, check = check.skipped, None
    return RecordedRun(topic_timings(dataset), solve_t, solve_us, check, steps, problem)
