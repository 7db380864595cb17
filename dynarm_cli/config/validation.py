"""The one translator of pydantic validation errors into dynarm's one-line config errors.

Every config schema (scenario, sweep, topic map, robot file, suite) is a pydantic model; a
:class:`pydantic.ValidationError` becomes one line::

    <file>: <dotted.key>: <what is wrong> (allowed: <what is allowed>); <next error>; ...

* the dotted key is the user's key path (``task.start[1]``, aliases such as ``set``, the tag of a
  discriminated union dropped, list items optionally labelled with one of their keys:
  ``topics[2](/joint_states).fields``);
* an unknown key lists the allowed keys of the mapping it is in;
* ``(allowed: …)`` is the ``description`` of the field (or of the item type of a list or mapping,
  ``dict[str, Annotated[X, Field(description=...)]]``) where the message does not say it itself;
* unknown keys are reported first (a typo usually also makes a key "missing"), then at most
  three errors and a count of the rest.
"""

from __future__ import annotations

import re
import types
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Annotated, Any, Literal, Union, get_args, get_origin

from pydantic import BaseModel, ValidationError
from pydantic.fields import FieldInfo

from dynarm_cli.config.values import (
    CUSTOM_ERROR_TYPE,
    clip,
    describe_value,
    format_bound,
    literal,
    one_line,
)

__all__ = ["MAX_REPORTED_ERRORS", "allowed_keys", "describe_error", "format_validation_error"]

#: Errors spelled out in one message; the rest are counted.
MAX_REPORTED_ERRORS = 3

_SIMPLE_KEY_RE = re.compile(r"[A-Za-z0-9_.-]+")

_CONSTRAINT_MESSAGES: dict[str, tuple[str, str]] = {
    "greater_than": (">", "gt"),
    "greater_than_equal": (">=", "ge"),
    "less_than": ("<", "lt"),
    "less_than_equal": ("<=", "le"),
}


def _user_key(name: str, info: FieldInfo) -> str:
    """The YAML key of a field (its alias where it has one)."""
    return info.alias or name


def allowed_keys(model: type[BaseModel], hidden: frozenset[str] = frozenset()) -> str:
    """Comma-separated YAML keys of ``model`` in declaration order (``hidden`` left out)."""
    keys = (_user_key(n, f) for n, f in model.model_fields.items())
    return ", ".join(k for k in keys if k not in hidden)


def _field(model: type[BaseModel], key: object) -> FieldInfo | None:
    """The field of ``model`` whose YAML key is ``key``."""
    for name, info in model.model_fields.items():
        if _user_key(name, info) == key:
            return info
    return None


# --------------------------------------------------------------------------------------------
# What a location element indexes into
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Node:
    """The shape the next location element indexes into.

    ``model``: the element is a field key. ``tags``: the element may be the tag of a union member
    (dropped from the path). ``items``: the element is a mapping key or list index, and the item
    annotations follow (one, or one per position of a fixed tuple). Otherwise a leaf.
    """

    model: type[BaseModel] | None = None
    tags: dict[str, type[BaseModel]] = field(default_factory=dict)
    discriminator: str | None = None
    items: tuple[object, ...] = ()


_LEAF = _Node()


def _strip(annotation: object) -> tuple[object, str | None]:
    """``Annotated[X, ...]`` -> ``X``, ``X | None`` -> ``X``; with a discriminator found on the way."""
    discriminator: str | None = None
    while True:
        if get_origin(annotation) is Annotated:
            annotation, *metadata = get_args(annotation)
            for item in metadata:
                found = getattr(item, "discriminator", None)
                if isinstance(found, str):
                    discriminator = found
            continue
        if get_origin(annotation) in (Union, types.UnionType):
            members = [a for a in get_args(annotation) if a is not type(None)]
            if len(members) == 1:
                annotation = members[0]
                continue
        return annotation, discriminator


def _description(annotation: object) -> str | None:
    """The ``description`` of a ``Field`` in ``Annotated[X, Field(description=...)]``, if any."""
    while get_origin(annotation) is Annotated:
        annotation, *metadata = get_args(annotation)
        for item in metadata:
            found = getattr(item, "description", None)
            if isinstance(found, str):
                return found
    return None


def _tag_values(model: type[BaseModel], discriminator: str) -> list[str]:
    """The values of ``model``'s ``Literal`` discriminator field."""
    info = model.model_fields.get(discriminator)
    if info is None:
        return []
    annotation, _ = _strip(info.annotation)
    if get_origin(annotation) is Literal:
        return [str(v) for v in get_args(annotation)]
    return []


def _node(annotation: object, info: FieldInfo | None = None) -> _Node:
    """Classify a field annotation (see :class:`_Node`)."""
    annotation, discriminator = _strip(annotation)
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return _Node(model=annotation)
    origin = get_origin(annotation)
    args = get_args(annotation)
    if origin in (Union, types.UnionType):
        models = [_strip(a)[0] for a in args]
        members = [m for m in models if isinstance(m, type) and issubclass(m, BaseModel)]
        if info is not None and isinstance(info.discriminator, str):
            discriminator = info.discriminator
        tags: dict[str, type[BaseModel]] = {}
        for member in members:
            tags[member.__name__] = member
            for tag in _tag_values(member, discriminator) if discriminator else []:
                tags[tag] = member
        return _Node(tags=tags, discriminator=discriminator) if members else _LEAF
    if isinstance(origin, type) and issubclass(origin, Mapping) and len(args) == 2:
        return _Node(items=(args[1],))
    if origin is tuple and args:
        return _Node(items=(args[0],) if args[-1] is Ellipsis else args)
    if isinstance(origin, type) and issubclass(origin, Sequence) and args:
        return _Node(items=(args[0],))
    return _LEAF


def _key_text(key: object) -> str:
    """Render one mapping key or list index of a dotted path."""
    if isinstance(key, str) and _SIMPLE_KEY_RE.fullmatch(key):
        return key
    if isinstance(key, int) and not isinstance(key, bool):
        return f"[{key}]"
    return clip(repr(key))


class _Location:
    """Where a pydantic error points, translated to the user's dotted key path."""

    def __init__(
        self,
        loc: tuple[int | str, ...],
        root: type[BaseModel],
        data: object,
        label_key: str | None,
    ) -> None:
        self.path = ""
        self.hint: str | None = None
        self.parent: type[BaseModel] | None = root
        self.tags: dict[str, type[BaseModel]] = {}
        self.discriminator: str | None = None
        node = _Node(model=root)
        for element in loc:
            if element == "[key]":  # pydantic's marker of an invalid mapping key
                continue
            if node.tags and isinstance(element, str) and element in node.tags:
                node = _Node(model=node.tags[element])
                continue
            self._append(element)
            if isinstance(element, int):
                items = data if isinstance(data, (list, tuple)) else ()
                data = items[element] if 0 <= element < len(items) else None
                if label_key and isinstance(data, Mapping):
                    label = data.get(label_key)
                    if isinstance(label, str):
                        self.path += f"({clip(label)})"
            else:
                data = data.get(element) if isinstance(data, Mapping) else None
            if node.model is not None:
                self.parent = node.model
                info = _field(node.model, element)
                self.hint = info.description if info is not None else None
                node = _node(info.annotation, info) if info is not None else _LEAF
            elif node.items:
                self.parent = None
                # a list index, a tuple position, or a mapping key (any key, an int too: -2)
                position = element if isinstance(element, int) else -1
                item = node.items[position if 0 <= position < len(node.items) else 0]
                self.hint = _description(item) or self.hint  # else the container's
                node = _node(item)
            else:
                self.parent = None
                node = _LEAF
        self.model_here = node.model
        self.tags = node.tags
        self.discriminator = node.discriminator

    def _append(self, element: object) -> None:
        piece = _key_text(element)
        self.path += piece if piece.startswith("[") or not self.path else "." + piece

    @property
    def dotted(self) -> str:
        """The dotted key path, or ``(top level)``."""
        return self.path or "(top level)"

    @property
    def last_key(self) -> str:
        """The last plain key of the path (``task`` for ``sim.task``)."""
        return re.split(r"[.\[]", self.path)[-1] if self.path else "value"


# --------------------------------------------------------------------------------------------
# Messages
# --------------------------------------------------------------------------------------------


def describe_error(
    error: Mapping[str, Any],
    root: type[BaseModel],
    *,
    data: object = None,
    label_key: str | None = None,
) -> str:
    """Turn one pydantic error into ``dotted.key: what is wrong (allowed: ...)``.

    Args:
        error: one item of ``ValidationError.errors()``.
        root: the model that was validated.
        data: the validated input (needed for ``label_key``).
        label_key: a key whose string value labels list items in the path.
    """
    loc = _Location(tuple(error.get("loc", ())), root, data, label_key)
    kind: str = error.get("type", "")
    ctx: Mapping[str, Any] = error.get("ctx") or {}
    value = error.get("input")
    hint = loc.hint
    path = loc.dotted
    message: str

    if kind == "extra_forbidden":
        allowed = allowed_keys(loc.parent) if loc.parent is not None else None
        return f"{path}: unknown key" + (f" (allowed: {allowed})" if allowed else "")
    if kind == "invalid_key":
        allowed = allowed_keys(loc.parent) if loc.parent is not None else None
        message = f"unknown key {describe_value(value)}, keys must be strings"
        return f"{path}: {message}" + (f" (allowed: {allowed})" if allowed else "")
    if kind in ("union_tag_invalid", "union_tag_not_found"):
        disc = loc.discriminator or str(ctx.get("discriminator", "type")).strip("'")
        allowed = ", ".join(t for t, m in loc.tags.items() if t != m.__name__)
        if kind == "union_tag_not_found":
            return f"{path}.{disc}: required key is missing (allowed: {allowed})"
        tag = value.get(disc) if isinstance(value, Mapping) else ctx.get("tag")
        return f"{path}.{disc}: unknown {loc.last_key} {disc} {literal(tag)} (allowed: {allowed})"
    if kind == "literal_error":
        expected = str(ctx.get("expected", "")).replace("'", "").replace(" or ", ", ")
        return f"{path}: invalid value {literal(value)} (allowed: {expected})"
    if kind in _CONSTRAINT_MESSAGES:
        symbol, key = _CONSTRAINT_MESSAGES[kind]
        bound = ctx.get(key)
        if isinstance(bound, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)  # a float field given a YAML integer: show the value used
        return f"{path}: must be {symbol} {format_bound(bound)}, got {describe_value(value)}"
    if kind == CUSTOM_ERROR_TYPE and not loc.path:
        return str(error.get("msg", ""))  # a check across keys names its keys itself

    if kind == "missing":
        message = "required key is missing"
    elif kind == CUSTOM_ERROR_TYPE:
        message = str(error.get("msg", ""))
    elif kind in ("value_error", "assertion_error"):
        message = str(error.get("msg", "")).removeprefix("Value error, ")
        message = message.removeprefix("Assertion failed, ")
    elif kind in ("model_type", "model_attributes_type", "dict_type"):
        message = f"must be a mapping, got {describe_value(value)}"
        if loc.model_here is not None and hint in (None, "mapping"):
            hint = f"mapping with keys {allowed_keys(loc.model_here)}"
    elif kind in ("tuple_type", "list_type"):
        message = f"must be a list, got {describe_value(value)}"
    elif kind in ("too_short", "too_long"):
        least = kind == "too_short"
        count = ctx.get("min_length" if least else "max_length")
        if least and count == 1:
            message = "must not be empty"
        else:
            message = (
                f"must have {'at least' if least else 'at most'} {count} item(s), "
                f"got {ctx.get('actual_length')}"
            )
    elif kind == "string_type":
        message = f"must be a string, got {describe_value(value)}"
    elif kind == "string_too_short":
        message = "must not be empty"
    elif kind == "string_pattern_mismatch":
        message = f"invalid characters in {describe_value(value)}"
    elif kind in ("int_type", "int_from_float", "int_parsing"):
        message = f"must be an integer, got {describe_value(value)}"
    elif kind in ("float_type", "float_parsing"):
        message = f"must be a number, got {describe_value(value)}"
    elif kind == "finite_number":
        message = f"must be a finite number, got {describe_value(value)}"
    elif kind in ("bool_type", "bool_parsing"):
        message = f"must be true or false, got {describe_value(value)}"
    else:
        message = str(error.get("msg", kind))
    if hint and "(allowed:" not in message:
        message += f" (allowed: {hint})"
    return f"{path}: {message}"


def format_validation_error(
    source: str,
    exc: ValidationError,
    root: type[BaseModel],
    *,
    data: object = None,
    label_key: str | None = None,
) -> str:
    """One line ``<source>: <error>; <error>; ...`` for a pydantic ``ValidationError``.

    Args:
        source: the file as named in messages.
        exc: the error of ``root.model_validate(data)``.
        root: the validated model.
        data: the validated input (for ``label_key``).
        label_key: a key whose string value labels list items in the path (``topic``).
    """
    errors = exc.errors(include_url=False)
    # pydantic also reports a too-short list when its only item is invalid: keep the item's error.
    inner = [tuple(e.get("loc", ())) for e in errors]
    errors = [
        e
        for e in errors
        if e.get("type") != "too_short"
        or not any(
            len(o) > len(tuple(e["loc"])) and o[: len(e["loc"])] == tuple(e["loc"]) for o in inner
        )
    ]
    # An unknown key is usually the cause of a "missing" one (a typo): report it first.
    errors.sort(key=lambda e: e.get("type") != "extra_forbidden")
    described: list[str] = []
    for error in errors:
        text = describe_error(error, root, data=data, label_key=label_key)
        if text not in described:
            described.append(text)
    shown = described[:MAX_REPORTED_ERRORS]
    more = len(described) - len(shown)
    summary = "; ".join(shown) + (f"; ... and {more} more error(s)" if more else "")
    return one_line(f"{source}: {summary}")
