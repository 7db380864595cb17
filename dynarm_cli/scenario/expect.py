"""The ``expect:`` block of scenario and sweep files: bounds on named summary metrics.

::

    expect:
      tracking.ee_pos_error_max: {max: 0.01}      # [m]
      rotors.*.steps_at_max: {max: 0}             # every rotor: never at thrust_max
      totals.max_residual: {max: 1.0e-6}          # [N·m]: the ID residual
      timing.real_time_factor: {min: 1.0}

A key is a metric of the summary schema (``docs/summary.md``; the same names as the sweep table's
columns), with ``*``/``?``/``[…]`` wildcards allowed in the joint or rotor name only. Which names
exist is checked against the summary schema and the robot by
:func:`dynarm_cli.metrics.expect.resolve_expectations` before anything runs; this module checks
the shape of the block (here: a dotted name and a mapping with ``min`` and/or ``max``).
"""

from __future__ import annotations

import re

from pydantic import Field, model_validator

from dynarm_cli.config import describe_value as _got
from dynarm_cli.config import fail as _fail
from dynarm_cli.scenario.values import Frozen, Real

__all__ = ["EXPECT_KEY_RE", "Bound", "check_expect_key"]

#: A metric name or pattern: dotted segments of letters, digits, ``_`` and glob characters.
EXPECT_KEY_RE = re.compile(r"[A-Za-z0-9_*?\[\]!-]+(\.[A-Za-z0-9_*?\[\]!-]+)*")


class Bound(Frozen):
    """Bounds on one metric: ``min <= value <= max`` (either may be left out, not both)."""

    min: Real | None = Field(default=None, description="number: the smallest value allowed")
    max: Real | None = Field(default=None, description="number: the largest value allowed")

    @model_validator(mode="after")
    def _one_bound(self) -> Bound:
        """At least one bound, and ``min <= max``."""
        if self.min is None and self.max is None:
            raise _fail("needs min or max (allowed: a mapping with min and/or max, numbers)")
        if self.min is not None and self.max is not None and self.min > self.max:
            raise _fail(f"min {self.min:g} > max {self.max:g} (allowed: min <= max)")
        return self

    def text(self) -> str:
        """``<= 0.01``, ``>= 1``, or ``in [a, b]``."""
        if self.min is None:
            return f"<= {self.max:.6g}"
        if self.max is None:
            return f">= {self.min:.6g}"
        return f"in [{self.min:.6g}, {self.max:.6g}]"


def check_expect_key(key: object) -> str:
    """An ``expect`` key: a dotted metric name, globs allowed (e.g. ``rotors.*.steps_at_max``)."""
    if not isinstance(key, str) or not EXPECT_KEY_RE.fullmatch(key):
        raise _fail(
            f"{_got(key)} is not a dotted summary metric name (allowed: e.g. "
            "tracking.ee_pos_error_max, rotors.*.steps_at_max, totals.max_residual)"
        )
    return key
