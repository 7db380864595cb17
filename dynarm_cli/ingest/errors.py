"""Errors of robot-log ingestion; every one is a one-line :class:`~dynarm_cli.errors.DynarmError`."""

from __future__ import annotations

from dynarm_cli.errors import DynarmError, LogFormatError


class TopicMapError(DynarmError):
    """A topic-map YAML file is missing, malformed, or has an unknown key or bad value."""


class BagReadError(LogFormatError):
    """A bag or log is missing, of an unknown format, truncated or corrupt."""


class UnknownMessageTypeError(LogFormatError):
    """A needed topic has a message type with no definition in the bag, the store or a .msg dir."""


class MissingTopicsError(LogFormatError):
    """The bag has none of the topics the topic map needs (or lacks a required one)."""


class BagWriteError(DynarmError):
    """A bag cannot be written (target exists, bad option)."""


__all__ = [
    "BagReadError",
    "BagWriteError",
    "MissingTopicsError",
    "TopicMapError",
    "UnknownMessageTypeError",
]
