"""Metrics of recorded runs: typed, frozen results with ``to_json()`` / ``from_json()``.

* :mod:`~dynarm_cli.metrics.limits` — joint/rotor peaks, limit checks, saturation;
* :mod:`~dynarm_cli.metrics.tracking` — closed-loop tracking errors;
* :mod:`~dynarm_cli.metrics.solver` — run totals and ID solve times;
* :mod:`~dynarm_cli.metrics.id_check` — the ID consistency check;
* :mod:`~dynarm_cli.metrics.analysis` — everything ``dynarm analyze`` adds;
* :mod:`~dynarm_cli.metrics.compare` — runs side by side;
* :mod:`~dynarm_cli.metrics.summary` — ``summary.json`` (schema: ``docs/summary.md``).
"""

from __future__ import annotations

from dynarm_cli.metrics.limits import LIMIT_TOL, Saturation, SaturationCount, steps_at_limit
from dynarm_cli.metrics.result import JsonResult, ResultFormatError, json_ready
from dynarm_cli.metrics.summary import (
    SUMMARY_VERSION,
    RunSummary,
    RunTiming,
    read_summary,
    summarize,
    write_summary,
)

__all__ = [
    "LIMIT_TOL",
    "SUMMARY_VERSION",
    "JsonResult",
    "ResultFormatError",
    "RunSummary",
    "RunTiming",
    "Saturation",
    "SaturationCount",
    "json_ready",
    "read_summary",
    "steps_at_limit",
    "summarize",
    "write_summary",
]
