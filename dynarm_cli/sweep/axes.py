"""The axes of a sweep file: ``values``, ``grid``, ``linspace``, ``logspace``, ``random``.

See :mod:`dynarm_cli.sweep.spec` for the file format. Generated numbers are rounded to
:data:`SIGNIFICANT_DIGITS` significant digits, so ``0.1`` prints as ``0.1``.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Mapping
from typing import Any

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    StrictBool,
    StrictInt,
    field_validator,
    model_validator,
)

from dynarm_cli.config import describe_value as _got
from dynarm_cli.config import fail as _fail
from dynarm_cli.config import finite_float as _finite

__all__ = [
    "AXIS_KINDS",
    "SIGNIFICANT_DIGITS",
    "AxisSpec",
    "RandomSpec",
    "RangeSpec",
    "check_data",
]

#: The axis kinds of a sweep file, in the order they are documented.
AXIS_KINDS: tuple[str, ...] = ("values", "grid", "logspace", "linspace", "random")
#: Significant digits generated numbers (linspace, logspace, random) are rounded to.
SIGNIFICANT_DIGITS = 12


def check_data(value: object, where: str = "") -> None:
    """Require plain JSON-like data (so a value can be hashed, stored and put in the table)."""
    prefix = f"{where}: " if where else ""
    if value is None or isinstance(value, (bool, str, int)):
        return
    if isinstance(value, float):
        if not math.isfinite(value):
            raise _fail(f"{prefix}must be a finite number, got {_got(value)}")
        return
    if isinstance(value, list):
        for index, item in enumerate(value):
            check_data(item, f"{where}[{index}]")
        return
    if isinstance(value, dict):
        for key, item in value.items():
            if not isinstance(key, str):
                raise _fail(f"{prefix}mapping keys must be strings, got {_got(key)}")
            check_data(item, f"{where}.{key}" if where else key)
        return
    raise _fail(
        f"{prefix}must be a number, string, boolean, null, list or mapping, got {_got(value)}"
    )


def _round(value: float) -> float:
    """``value`` rounded to :data:`SIGNIFICANT_DIGITS` significant digits."""
    return float(f"{value:.{SIGNIFICANT_DIGITS}g}")


class Strict(BaseModel):
    """Base of the sweep models: immutable, unknown keys rejected."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class RangeSpec(Strict):
    """``{start, stop, num}`` of a ``linspace`` or ``logspace`` axis."""

    start: float = Field(description="number")
    stop: float = Field(description="number")
    num: StrictInt = Field(ge=1, description="integer >= 1")

    @field_validator("start", "stop", mode="before")
    @classmethod
    def _number(cls, value: object) -> float:
        """Strict finite number."""
        return _finite(value)


class RandomSpec(Strict):
    """``{low, high, num, log}`` of a ``random`` axis."""

    low: float = Field(description="number")
    high: float = Field(description="number > low")
    num: StrictInt = Field(ge=1, description="integer >= 1")
    log: StrictBool = Field(default=False, description="true (log-uniform, low > 0) or false")

    @field_validator("low", "high", mode="before")
    @classmethod
    def _number(cls, value: object) -> float:
        """Strict finite number."""
        return _finite(value)

    @model_validator(mode="after")
    def _ordered(self) -> RandomSpec:
        """``low < high``; ``low > 0`` for log-uniform samples."""
        if not self.high > self.low:
            raise _fail(f"high must be > low, got low {self.low!r}, high {self.high!r}")
        if self.log and self.low <= 0:
            raise _fail(f"low must be > 0 with log: true, got {self.low!r}")
        return self


class AxisSpec(Strict):
    """One axis: exactly one of ``values``, ``grid``, ``logspace``, ``linspace``, ``random``."""

    values: list[Any] | None = Field(default=None, description="non-empty list of values")
    grid: list[Any] | None = Field(default=None, description="non-empty list of values")
    logspace: RangeSpec | None = Field(
        default=None, description="mapping with start > 0, stop > 0, num >= 1"
    )
    linspace: RangeSpec | None = Field(
        default=None, description="mapping with start, stop, num >= 1"
    )
    random: RandomSpec | None = Field(
        default=None, description="mapping with low, high, num >= 1, log"
    )

    @model_validator(mode="before")
    @classmethod
    def _one_kind(cls, data: object) -> object:
        """Accept a bare list as ``values``; require exactly one axis kind."""
        if isinstance(data, list):
            return {"values": data}
        if not isinstance(data, Mapping):
            raise _fail(
                f"must be a list or a mapping with one of {', '.join(AXIS_KINDS)}, got {_got(data)}"
            )
        kinds = [k for k in data if k in AXIS_KINDS]
        if len(kinds) > 1:
            raise _fail(f"has {len(kinds)} axis kinds ({', '.join(kinds)}), give exactly one")
        if not kinds and not [k for k in data if k not in AXIS_KINDS]:
            raise _fail(f"is empty (allowed: one of {', '.join(AXIS_KINDS)})")
        return data

    @field_validator("values", "grid")
    @classmethod
    def _listed(cls, value: list[Any] | None) -> list[Any] | None:
        """Non-empty list of plain data."""
        if value is None:
            return None
        if not value:
            raise _fail("must not be an empty list")
        for index, item in enumerate(value):
            check_data(item, f"[{index}]")
        return value

    @field_validator("logspace")
    @classmethod
    def _positive(cls, value: RangeSpec | None) -> RangeSpec | None:
        """Both ends of a geometric range are > 0."""
        if value is not None and (value.start <= 0 or value.stop <= 0):
            raise _fail(
                f"start and stop must be > 0, got start {value.start!r}, stop {value.stop!r}"
            )
        return value

    @model_validator(mode="after")
    def _has_kind(self) -> AxisSpec:
        """Exactly one kind is set (unknown keys are reported by ``extra="forbid"``)."""
        if sum(getattr(self, k) is not None for k in AXIS_KINDS) != 1:
            raise _fail(f"give exactly one of {', '.join(AXIS_KINDS)}")
        return self

    @property
    def kind(self) -> str:
        """The axis kind (one of :data:`AXIS_KINDS`)."""
        return next(k for k in AXIS_KINDS if getattr(self, k) is not None)

    def size(self) -> int:
        """Number of values of the axis."""
        if self.values is not None:
            return len(self.values)
        if self.grid is not None:
            return len(self.grid)
        spec = self.logspace or self.linspace or self.random
        assert spec is not None
        return spec.num

    def expand(self, key: str, seed: int) -> list[Any]:
        """The axis values, in order (see the module docstring for each kind).

        Args:
            key: the axis' dotted key (seeds a ``random`` axis together with ``seed``).
            seed: the sweep's ``seed``.
        """
        import numpy as np

        if self.values is not None:
            return list(self.values)
        if self.grid is not None:
            return list(self.grid)
        if self.linspace is not None:
            r = self.linspace
            return [_round(float(v)) for v in np.linspace(r.start, r.stop, r.num)]
        if self.logspace is not None:
            r = self.logspace
            return [_round(float(v)) for v in np.geomspace(r.start, r.stop, r.num)]
        assert self.random is not None
        rs = self.random
        rng = np.random.default_rng([seed, zlib.crc32(key.encode("utf-8"))])
        if rs.log:
            samples = 10.0 ** rng.uniform(math.log10(rs.low), math.log10(rs.high), rs.num)
        else:
            samples = rng.uniform(rs.low, rs.high, rs.num)
        return [_round(float(v)) for v in samples]
