"""Batch scenario sweeps (``dynarm sweep``) and automatic weight tuning (``dynarm tune``).

- :mod:`~dynarm_cli.sweep.spec`: the sweep-file schema (:func:`load_sweep`); the axis kinds in
  :mod:`~dynarm_cli.sweep.axes`.
- :mod:`~dynarm_cli.sweep.points`: expansion into validated points with stable ids.
- :mod:`~dynarm_cli.sweep.runner`: one point in a worker process (:func:`run_point`).
- :mod:`~dynarm_cli.sweep.engines`: local process pool and Dask engines.
- :mod:`~dynarm_cli.sweep.api`: :func:`run_sweep`.
- :mod:`~dynarm_cli.sweep.table`, :mod:`~dynarm_cli.sweep.report`: the table and the report.
- :mod:`~dynarm_cli.sweep.tune`: :func:`~dynarm_cli.sweep.tune.tune` of W1/W2.

See ``docs/sweeps.md``. Heavy libraries (pinocchio, dask, matplotlib) load only when used.
"""

from __future__ import annotations

from dynarm_cli.sweep.api import SweepProgress, SweepResult, run_sweep
from dynarm_cli.sweep.engines import DaskEngine, LocalEngine, default_workers, make_engine
from dynarm_cli.sweep.errors import SweepEngineError, SweepError, TuneError, WorkerDiedError
from dynarm_cli.sweep.points import SweepPoint, expand_points
from dynarm_cli.sweep.runner import PointResult, PointTask, run_point
from dynarm_cli.sweep.spec import Sweep, load_sweep, parse_sweep

__all__ = [
    "DaskEngine",
    "LocalEngine",
    "PointResult",
    "PointTask",
    "Sweep",
    "SweepEngineError",
    "SweepError",
    "SweepPoint",
    "SweepProgress",
    "SweepResult",
    "TuneError",
    "WorkerDiedError",
    "default_workers",
    "expand_points",
    "load_sweep",
    "make_engine",
    "parse_sweep",
    "run_point",
    "run_sweep",
]
