"""Offline analysis of real-robot and Gazebo logs: ROS 1 / ROS 2 bags and dynarm logs.

Public API (imported lazily, so ``import dynarm_cli.ingest`` does not load rosbags):

- :func:`load_dataset` → :class:`Dataset`: read a dynarm log or bags onto one time grid.
- :func:`analyze`, :func:`compare_runs`, :func:`dataset_to_log`: metrics and the bridge to
  :func:`~dynarm_cli.analysis.summary.summarize` and the report.
- :func:`export_dataset`: CSV / Parquet of the aligned data.
- :func:`bag_info`, :func:`format_info`: ``dynarm info``.
- :func:`dynarm_log_to_bag`: write a dynarm log as an authors'-format bag.
- :func:`load_topic_map`, :data:`DEFAULT_TOPIC_MAP`: topic maps.

See ``docs/robot-logs.md``.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS: dict[str, str] = {
    "load_dataset": "dynarm_cli.ingest.reader",
    "detect_format": "dynarm_cli.ingest.reader",
    "dataset_from_log": "dynarm_cli.ingest.reader",
    "Dataset": "dynarm_cli.ingest.dataset",
    "Quantity": "dynarm_cli.ingest.dataset",
    "Skipped": "dynarm_cli.ingest.dataset",
    "analyze": "dynarm_cli.ingest.analysis",
    "compare_runs": "dynarm_cli.ingest.analysis",
    "dataset_to_log": "dynarm_cli.ingest.analysis",
    "id_consistency": "dynarm_cli.ingest.analysis",
    "export_dataset": "dynarm_cli.ingest.export",
    "bag_info": "dynarm_cli.ingest.info",
    "format_info": "dynarm_cli.ingest.info",
    "InfoResult": "dynarm_cli.ingest.info",
    "dynarm_log_to_bag": "dynarm_cli.ingest.convert",
    "load_topic_map": "dynarm_cli.ingest.topic_map",
    "DEFAULT_TOPIC_MAP": "dynarm_cli.ingest.topic_map",
    "QUANTITIES": "dynarm_cli.ingest.topic_map",
    "BagReadError": "dynarm_cli.ingest.errors",
    "BagWriteError": "dynarm_cli.ingest.errors",
    "MissingTopicsError": "dynarm_cli.ingest.errors",
    "TopicMapError": "dynarm_cli.ingest.errors",
    "UnknownMessageTypeError": "dynarm_cli.ingest.errors",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    """Import the public names on first use."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)
