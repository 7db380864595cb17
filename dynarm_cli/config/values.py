"""One-line descriptions of user-supplied values and the strict number check of every config file.

Shared by every YAML schema (scenario, sweep, topic map, robot file, suite) so that a bad value is
described the same way whichever file it is in.
"""

from __future__ import annotations

import math
import numbers
import re
from collections.abc import Mapping
from pathlib import Path

from pydantic_core import PydanticCustomError

__all__ = [
    "CUSTOM_ERROR_TYPE",
    "clip",
    "describe_value",
    "fail",
    "finite_float",
    "format_bound",
    "literal",
    "name_from_source",
    "one_line",
]

#: pydantic error type of the messages raised with :func:`fail` (used verbatim by the translator).
CUSTOM_ERROR_TYPE = "dynarm"

_CLIP = 40

_LINE_BREAKS = str.maketrans(
    {c: repr(c)[1:-1] for c in "\n\r\v\f\x1c\x1d\x1e\x85\u2028\u2029"},
)


def one_line(text: str) -> str:
    """``text`` with every character that would start a new line escaped (``\\n`` …)."""
    return text.translate(_LINE_BREAKS)


def clip(text: str, limit: int = _CLIP) -> str:
    """Shorten ``text`` to at most ``limit`` characters, marking the cut with an ellipsis."""
    return text if len(text) <= limit else text[: limit - 3] + "..."


def describe_value(value: object) -> str:
    """Describe a user-supplied value briefly and on one line, in YAML terms.

    ``null``, ``true``, ``5``, ``string 'x'``, ``a mapping with 2 key(s)``, ``a list of 3 item(s)``.
    """
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, numbers.Number):
        try:
            return clip(repr(value))
        except ValueError:  # integer too large to convert to text
            return "a very large integer"
    if isinstance(value, str):
        return "string " + clip(repr(value))
    if isinstance(value, Mapping):
        return f"a mapping with {len(value)} key(s)"
    if isinstance(value, (list, tuple)):
        return f"a list of {len(value)} item(s)"
    return f"a value of type {type(value).__name__}"


def literal(value: object) -> str:
    """Describe a value given where one of a few words was expected (``'zz'``, ``5``, ``null``)."""
    return clip(repr(value)) if isinstance(value, str) else describe_value(value)


def format_bound(value: object) -> str:
    """Format a constraint bound from pydantic's error context (``0.0`` -> ``0``)."""
    if isinstance(value, float) and value.is_integer():
        return str(int(value))
    return str(value)


def fail(message: str) -> PydanticCustomError:
    """A pydantic error whose message the translator uses verbatim (braces are safe)."""
    return PydanticCustomError(CUSTOM_ERROR_TYPE, "{message}", {"message": message})


def finite_float(value: object) -> float:
    """Accept a real number (YAML int or float) and return it as a finite float.

    Rejects strings, booleans, null, containers, NaN and +-inf, so nothing is silently coerced.

    Raises:
        PydanticCustomError: (:func:`fail`) naming what was given instead.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise fail(f"must be a number, got {describe_value(value)}")
    try:
        result = float(value)
    except (OverflowError, ValueError) as exc:
        raise fail("must be a finite number, got a number too large for a float") from exc
    if not math.isfinite(result):
        raise fail(f"must be a finite number, got {describe_value(value)}")
    return result


def name_from_source(source: str, fallback: str) -> str:
    """A default ``name`` from the file stem of ``source``, made to match ``[A-Za-z0-9_.-]+``."""
    stem = Path(source).stem if source else ""
    return re.sub(r"[^A-Za-z0-9_.-]", "_", stem) or fallback
