"""What ``dynarm analyze`` does differently for a flight log (``base: floating``; docs/flight.md).

A flight log is analysed with its robot's flying variant, as the run was made: the root link
free, its pose in the log's flight channels (``/dynarm/flight/base_pose*``,
:mod:`dynarm_cli.log.flight_channels`). :func:`flight_analysis` gives, for such a run:

- ``flight_metrics``: the run's own :class:`~dynarm_cli.metrics.flight.FlightMetrics`, computed
  from the log (:func:`~dynarm_cli.metrics.flight.log_flight_metrics`) on the log's own steps;
- the measured base for the end effector's forward kinematics
  (:class:`~dynarm_cli.metrics.ee.BasePose`), or why there is none;
- why the ID consistency check does not run: the whole-body flight ID decides the base
  acceleration too, and the log carries q̈ of the joints only.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from dynarm_cli.log.records import LogData
from dynarm_cli.metrics.ee import BasePose
from dynarm_cli.metrics.flight import (
    FLOATING,
    FlightChannelsError,
    FlightMetrics,
    flight_series,
    log_flight_metrics,
)
from dynarm_cli.runs.dataset import Dataset, Skipped

#: Why the ID consistency check does not run on a flight log.
FLIGHT_ID_CHECK_SKIPPED = (
    "flight log (base: floating): the whole-body flight ID decides the base acceleration as "
    "well as the joints', and the log carries q̈ of the joints only (no base-acceleration "
    "channel), so the ID cannot be re-solved at the logged accelerations"
)
#: …and what a plan has instead.
PLAN_RESIDUAL_NOTE = (
    "; the plan's own residual on all rows, base rows included, is flight_metrics.max_residual"
)


@dataclass(frozen=True)
class FlightAnalysis:
    """The flight side of the analysis of one run.

    Attributes:
        metrics: the flight metrics of the log's own steps (``None`` fields: not defined).
        fk_base: the measured base on the dataset's grid for the forward kinematics, or why
            there is none.
        id_check_skipped: why the ID consistency check does not run.
        skipped: what else was left out (unreadable flight channels), with the reason.
    """

    metrics: FlightMetrics
    fk_base: BasePose | str
    id_check_skipped: str
    skipped: tuple[Skipped, ...] = ()


def is_flight_run(dataset: Dataset) -> bool:
    """True for a dynarm log of a ``base: floating`` plan or simulation (resampled or not)."""
    meta = dataset.log_meta
    return meta is not None and meta.settings.get("base") == FLOATING


def _own_steps(dataset: Dataset) -> LogData:
    """The log on its own steps (read again when the dataset was resampled)."""
    if dataset.log is not None:
        return dataset.log
    from dynarm_cli.log.mcap_reader import read_log

    return read_log(Path(dataset.files[0]))


def flight_analysis(dataset: Dataset) -> FlightAnalysis | None:
    """The :class:`FlightAnalysis` of a flight run, ``None`` for any other run.

    Raises:
        LogFormatError: a resampled log whose file cannot be read again.
    """
    if not is_flight_run(dataset):
        return None
    log = _own_steps(dataset)
    skipped: list[Skipped] = []
    try:
        series = flight_series(log)
    except FlightChannelsError as exc:
        series = None
        skipped.append(Skipped("flight_metrics base errors", str(exc)))
    metrics = log_flight_metrics(log, series)
    fk_base: BasePose | str
    if series is None:
        fk_base = "flight log without readable base-pose channels: the root's pose is unknown"
    elif dataset.log is None:
        fk_base = (
            "flight log resampled (--rate): the base pose is on the log's own steps, not on "
            "the grid"
        )
    else:
        suffix = "_meas" if "base_pose_meas" in series.fields else ""
        n = dataset.n_steps
        fk_base = BasePose(series[f"base_pose{suffix}"][:n], series[f"base_twist{suffix}"][:n])
    reason = FLIGHT_ID_CHECK_SKIPPED + (PLAN_RESIDUAL_NOTE if log.meta.kind == "plan" else "")
    return FlightAnalysis(metrics, fk_base, reason, tuple(skipped))
