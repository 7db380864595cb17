"""The base of every metrics result: a frozen dataclass with ``to_json()`` and ``from_json()``.

``to_json`` gives plain JSON data (dicts, lists, numbers, strings, ``None``); non-finite floats
become ``None`` (JSON ``null``), never NaN or infinity. ``from_json`` validates such data back into
the typed result (through pydantic), so reading a ``summary.json`` is the one typed way in.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, TypeVar

import numpy as np
from pydantic import TypeAdapter, ValidationError

from dynarm_cli.errors import DynarmError


class ResultFormatError(DynarmError):
    """A JSON document is not a valid metrics result (wrong version, key or value)."""


def num(value: float | np.floating[Any] | None) -> float | None:
    """A finite Python float, or ``None`` for missing / non-finite values."""
    if value is None:
        return None
    x = float(value)
    return x if math.isfinite(x) else None


def peak_abs(values: np.ndarray) -> float | None:
    """``max |values|``, or ``None`` when empty or not finite (a NaN anywhere gives ``None``)."""
    a = np.asarray(values, dtype=np.float64)
    return num(np.max(np.abs(a))) if a.size else None


def ratio(numerator: float | None, denominator: float) -> float | None:
    """``numerator / denominator`` or ``None`` when undefined (no value, zero or infinite limit)."""
    if numerator is None or not math.isfinite(denominator) or denominator == 0.0:
        return None
    return numerator / denominator


def json_ready(value: Any) -> Any:
    """Copy of ``value`` with numpy scalars as Python numbers and non-finite floats as None."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: json_ready(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return num(value)
    return value


_ADAPTERS: dict[type, TypeAdapter[Any]] = {}
_R = TypeVar("_R", bound="JsonResult")


def _adapter(cls: type) -> TypeAdapter[Any]:
    """The (cached) pydantic validator of a result class."""
    if cls not in _ADAPTERS:
        _ADAPTERS[cls] = TypeAdapter(cls)
    return _ADAPTERS[cls]


class JsonResult:
    """Mixin of the frozen result dataclasses: ``to_json()`` and ``from_json()``."""

    def to_json(self) -> dict[str, Any]:
        """Plain JSON data of the result (``None`` for undefined values)."""
        data = json_ready(self)
        assert isinstance(data, dict)
        return data

    @classmethod
    def from_json(cls: type[_R], data: object, source: str = "<json>") -> _R:
        """The result of :meth:`to_json` data.

        Raises:
            ResultFormatError: ``data`` does not fit the result's schema (names the first bad key).
        """
        try:
            result: _R = _adapter(cls).validate_python(data)
        except ValidationError as exc:
            err = exc.errors()[0]
            where = ".".join(str(p) for p in err["loc"]) or "(top level)"
            raise ResultFormatError(
                f"{source}: {where}: {err['msg']} (allowed: a {cls.__name__} as documented in "
                "docs/summary.md)"
            ) from None
        return result
