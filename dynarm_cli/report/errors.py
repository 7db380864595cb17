"""Errors of the report generator."""

from __future__ import annotations

from dynarm_cli.errors import DynarmError


class ReportError(DynarmError):
    """No figure can be drawn from the given logs, or an output format is unknown."""
