"""Analysis of dynarm logs (summaries, limit checks)."""

from __future__ import annotations

from dynarm_cli.analysis.summary import LIMIT_TOL, summarize, write_summary

__all__ = ["LIMIT_TOL", "summarize", "write_summary"]
