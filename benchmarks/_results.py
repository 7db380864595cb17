"""``RESULT key=value`` lines: the figures ``run_all.py`` gathers into its table of targets."""

from __future__ import annotations


def emit(key: str, value: float) -> None:
    """Print one machine-readable result line (after the script's own table)."""
    print(f"RESULT {key}={value:.6g}", flush=True)
