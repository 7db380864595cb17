"""ROS bag formats: topic maps, message types, ``dynarm info`` and the dynarm-log-to-bag writer.

Reading a bag into a run is :mod:`dynarm_cli.runs` (``load_dataset``); analysing it is
:mod:`dynarm_cli.metrics` (``analyze``). Public API (imported lazily, so
``import dynarm_cli.ingest`` does not load rosbags):

- :func:`bag_info`, :func:`format_info`: ``dynarm info``.
- :func:`dynarm_log_to_bag`: write a dynarm log as an authors'-format bag.
- :func:`load_topic_map`, :data:`DEFAULT_TOPIC_MAP`: topic maps.

See ``docs/robot-logs.md``.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS: dict[str, str] = {
    "bag_info": "dynarm_cli.ingest.info",
    "format_info": "dynarm_cli.ingest.info",
    "InfoResult": "dynarm_cli.ingest.info",
    "dynarm_log_to_bag": "dynarm_cli.ingest.convert",
    "load_topic_map": "dynarm_cli.ingest.topic_map",
    "DEFAULT_TOPIC_MAP": "dynarm_cli.ingest.topic_map",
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
