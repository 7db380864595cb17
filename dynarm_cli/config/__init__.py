"""Reading configuration: one YAML loader and one validation-error translator for every file.

Scenario, sweep, topic map, robot file and suite are all read by :func:`read_yaml` (size bound,
UTF-8, duplicate keys rejected, YAML 1.2 numbers, text and sha256 kept) and validated by a pydantic
model whose errors :func:`format_validation_error` turns into one line::

    <file>: <dotted.key>: <what is wrong> (allowed: <what is allowed>)

The rules are documented in ``docs/scenario.md`` ("How files are read").
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TypeVar

from pydantic import BaseModel, ValidationError

from dynarm_cli.config.validation import (
    MAX_REPORTED_ERRORS,
    allowed_keys,
    describe_error,
    format_validation_error,
)
from dynarm_cli.config.values import (
    CUSTOM_ERROR_TYPE,
    clip,
    describe_value,
    fail,
    finite_float,
    format_bound,
    literal,
    name_from_source,
    one_line,
)
from dynarm_cli.config.yaml_io import (
    MAX_YAML_BYTES,
    MAX_YAML_VALUES,
    ConfigDumper,
    ConfigLoader,
    ErrorFactory,
    PyConfigLoader,
    YamlDocument,
    dump_yaml,
    parse_yaml,
    read_yaml,
)

__all__ = [
    "CUSTOM_ERROR_TYPE",
    "MAX_REPORTED_ERRORS",
    "MAX_YAML_BYTES",
    "MAX_YAML_VALUES",
    "ConfigDumper",
    "ConfigLoader",
    "ErrorFactory",
    "PyConfigLoader",
    "YamlDocument",
    "allowed_keys",
    "clip",
    "describe_error",
    "describe_value",
    "dump_yaml",
    "fail",
    "finite_float",
    "format_bound",
    "format_validation_error",
    "literal",
    "name_from_source",
    "one_line",
    "parse_yaml",
    "read_yaml",
    "require_mapping",
    "validate_model",
]

ModelT = TypeVar("ModelT", bound=BaseModel)


def require_mapping(
    data: object,
    source: str,
    model: type[BaseModel],
    *,
    error: ErrorFactory,
    empty_hint: str | None = None,
) -> Mapping[object, object]:
    """``data`` if it is a mapping, else one ``error`` line: empty file, or a wrong top level.

    Args:
        data: the parsed document.
        source: the file as named in messages.
        model: the schema of the file (its keys are listed as allowed).
        error: the caller's error class.
        empty_hint: what to say is allowed in an empty file (default: the model's keys).
    """
    if isinstance(data, Mapping):
        return data
    keys = allowed_keys(model)
    if data is None:
        hint = empty_hint or f"a YAML mapping with keys {keys}"
        raise error(one_line(f"{source}: file is empty (allowed: {hint})"))
    raise error(
        one_line(
            f"{source}: top level must be a mapping of keys to values, "
            f"got {describe_value(data)} (allowed: keys {keys})"
        )
    )


def validate_model(
    model: type[ModelT],
    data: Mapping[object, object],
    source: str,
    *,
    error: ErrorFactory,
    label_key: str | None = None,
) -> ModelT:
    """``model.model_validate(data)``; a ``ValidationError`` becomes one ``error`` line
    (:func:`format_validation_error`, list items labelled by ``label_key``) without a traceback.

    Args:
        model: the schema of the file.
        data: the file's top-level mapping (:func:`require_mapping`).
        source: the file as named in messages.
        error: the caller's error class.
        label_key: a key whose string value labels list items in the path (``topic``).
    """
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        message = format_validation_error(source, exc, model, data=data, label_key=label_key)
        raise error(message) from None
