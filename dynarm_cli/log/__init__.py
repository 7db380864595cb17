"""The dynarm log format: MCAP files with ROS 2 messages, one message per channel and step.

Public API:

- :class:`LogMeta`, :class:`StepRecord`: what planners and simulators fill.
- :class:`McapLogWriter`: atomic writer (context manager).
- :func:`read_log` → :class:`LogData`, :func:`log_channels`: reading.
- :func:`atomic_write`: temporary file + rename for any output.

See ``docs/log-format.md`` for the channels, metadata keys and CSV columns (the CSV / Parquet
export is :func:`dynarm_cli.runs.export.export_log`).
"""

from __future__ import annotations

from dynarm_cli.log.atomic import atomic_write
from dynarm_cli.log.channels import CHANNELS, FORMAT_VERSION, Channel
from dynarm_cli.log.mcap_reader import ChannelInfo, log_channels, read_log
from dynarm_cli.log.mcap_writer import McapLogWriter, partial_log_path, write_log
from dynarm_cli.log.records import LogData, LogMeta, StepRecord

__all__ = [
    "CHANNELS",
    "FORMAT_VERSION",
    "Channel",
    "ChannelInfo",
    "LogData",
    "LogMeta",
    "McapLogWriter",
    "StepRecord",
    "atomic_write",
    "log_channels",
    "partial_log_path",
    "read_log",
    "write_log",
]
