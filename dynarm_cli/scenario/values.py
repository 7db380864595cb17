"""Value types and validators of scenario keys: finite numbers, points, weights, gains, options.

Numbers are validated strictly: YAML integers are accepted wherever a float is expected, but
strings, booleans, NaN and infinities are not. Every validator raises
:func:`~dynarm_cli.config.fail` with the message the user sees after ``<file>: <key>: ``.
"""

from __future__ import annotations

import numbers
import re
from collections.abc import Mapping
from typing import Annotated, Any, Union

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, PlainSerializer, PlainValidator
from pydantic_core import PydanticCustomError

from dynarm_cli.config import describe_value as _got
from dynarm_cli.config import fail as _fail
from dynarm_cli.config import finite_float as _finite_float

__all__ = [
    "Frozen",
    "GainField",
    "GainSpec",
    "JointName",
    "NonNegativeReal",
    "OptionKey",
    "OptionValue",
    "Point",
    "PositiveReal",
    "Real",
    "Vec3",
    "WeightField",
    "WeightSpec",
    "list_of",
]

Vec3 = tuple[float, float, float]
"""A point or vector ``[x, y, z]`` in the world frame {W} [m]."""

WeightSpec = Union[float, tuple[float, ...], dict[str, float]]  # noqa: UP007 (runtime alias)
"""Diagonal of a QP weight matrix: one scale for every entry, a list with one entry per joint
(W1) or rotor thrust (W2), or a mapping name -> weight (names are checked against the robot
later)."""

GainSpec = Union[float, dict[str, float]]  # noqa: UP007 (runtime alias)
"""A feedback gain: one value for every joint, or a mapping joint name -> value."""

_OPTION_KEY_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")

Real = Annotated[float, BeforeValidator(_finite_float)]
"""A finite float; YAML integers are accepted and converted."""
PositiveReal = Annotated[Real, Field(gt=0.0)]
NonNegativeReal = Annotated[Real, Field(ge=0.0)]


def _vec3(value: object) -> object:
    """Check that a point is a list of exactly three items before element-wise validation."""
    if not isinstance(value, (list, tuple)):
        raise _fail(f"must be a list of 3 numbers [x, y, z], got {_got(value)}")
    if len(value) != 3:
        raise _fail(f"must be a list of 3 numbers [x, y, z], got {len(value)} item(s)")
    return value


Point = Annotated[tuple[Real, Real, Real], BeforeValidator(_vec3)]
"""A validated ``[x, y, z]`` point [m]."""


def list_of(value: object, what: str) -> object:
    """Require a YAML list (not a string or mapping) before element-wise validation."""
    if not isinstance(value, (list, tuple)):
        raise _fail(f"must be a list of {what}, got {_got(value)}")
    return value


def _mapping_of_numbers(value: Mapping[Any, Any], *, strictly_positive: bool) -> dict[str, float]:
    """Validate a mapping name -> number (> 0 or >= 0) and return a plain dict of floats."""
    bound = "> 0" if strictly_positive else ">= 0"
    result: dict[str, float] = {}
    for key, item in value.items():
        if not isinstance(key, str) or not key:
            raise _fail(f"key {_got(key)} must be a non-empty string (a joint or rotor name)")
        number = _finite_float(item)
        if number < 0 or (strictly_positive and number == 0):
            raise _fail(f"{key}: must be {bound}, got {_got(number)}")
        result[key] = number
    return result


def _weight_spec(value: object) -> WeightSpec:
    """Validate a QP weight diagonal: number > 0, list of numbers > 0, or mapping name -> > 0."""
    if isinstance(value, Mapping):
        if not value:
            raise _fail("must not be an empty mapping")
        return _mapping_of_numbers(value, strictly_positive=True)
    if isinstance(value, (list, tuple)):
        if not value:
            raise _fail("must not be an empty list")
        items: list[float] = []
        for index, item in enumerate(value):
            try:
                number = _finite_float(item)
            except PydanticCustomError as exc:
                raise _fail(f"item {index}: {exc.message()}") from exc
            if number <= 0:
                raise _fail(f"item {index}: must be > 0, got {_got(number)}")
            items.append(number)
        return tuple(items)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise _fail(
            f"must be a number > 0, a list of numbers > 0 or a mapping name -> number > 0, "
            f"got {_got(value)}"
        )
    number = _finite_float(value)
    if number <= 0:
        raise _fail(f"must be > 0, got {_got(number)}")
    return number


def _gain_spec(value: object) -> GainSpec:
    """Validate a feedback gain: number >= 0 or mapping joint name -> number >= 0."""
    if isinstance(value, Mapping):
        return _mapping_of_numbers(value, strictly_positive=False)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise _fail(
            f"must be a number >= 0 or a mapping joint name -> number >= 0, got {_got(value)}"
        )
    number = _finite_float(value)
    if number < 0:
        raise _fail(f"must be >= 0, got {_got(number)}")
    return number


def _option_value(value: object) -> str | int | float | bool:
    """Validate a solver option value: a string, boolean, integer or finite float (kept as is)."""
    if isinstance(value, (str, bool, int)):
        return value
    if isinstance(value, float):
        return _finite_float(value)
    raise _fail(f"must be a string, boolean, integer or finite number, got {_got(value)}")


def _option_key(value: object) -> str:
    """Validate a solver option name: a Python identifier (it is passed as a keyword argument)."""
    if not isinstance(value, str) or not _OPTION_KEY_RE.fullmatch(value):
        raise _fail(f"option name must be an identifier, got {_got(value)}")
    return value


def _non_empty_name(value: object) -> str:
    """Validate a joint name used as a mapping key."""
    if not isinstance(value, str) or not value:
        raise _fail(f"joint name must be a non-empty string, got {_got(value)}")
    return value


def _as_is(value: object) -> object:
    """Serialize a union-typed value by its runtime type (tuple -> list in JSON mode)."""
    return value


_SERIALIZE_AS_IS = PlainSerializer(_as_is, return_type=Any)
WeightField = Annotated[WeightSpec, PlainValidator(_weight_spec), _SERIALIZE_AS_IS]
GainField = Annotated[GainSpec, PlainValidator(_gain_spec), _SERIALIZE_AS_IS]
OptionValue = Annotated[
    Union[str, int, float, bool],  # noqa: UP007
    PlainValidator(_option_value),
    _SERIALIZE_AS_IS,
]
OptionKey = Annotated[str, PlainValidator(_option_key)]
JointName = Annotated[str, PlainValidator(_non_empty_name)]


class Frozen(BaseModel):
    """Base of all scenario models: immutable, unknown keys rejected, no str -> number coercion."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
