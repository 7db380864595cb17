"""The one YAML loader of dynarm's configuration files (scenario, sweep, topic map, robot, suite).

Rules, the same for every file:

* the file is read with a size bound, :data:`MAX_YAML_BYTES` (4 MiB); a larger file is an error
  naming the file and the limit;
* the bytes must be UTF-8 (a leading byte-order mark is accepted);
* the loader is safe (no Python objects): libyaml's ``CSafeLoader`` where PyYAML was built with it
  (about 5× faster than the pure-Python one), else ``SafeLoader``;
* a key given twice in one mapping is an error (plain PyYAML silently keeps the last one); keys
  brought in by a ``<<`` merge may be overridden;
* numbers follow YAML 1.2 (the core schema): ``1e9``, ``1.0e9``, ``1E-3``, ``.5``, ``1.`` are
  floats, ``-12``, ``0o17``, ``0x1F`` integers, ``.inf``/``.nan`` infinity and NaN. PyYAML on its
  own implements YAML 1.1, where ``1e9`` (no dot, no exponent sign) is a string, ``010`` an octal
  number and ``1:30`` a base-60 integer; here ``010`` is 10 and ``1_000`` or ``1:30`` are strings;
* anything else is YAML 1.1 as PyYAML reads it (``true``/``false``/``yes``/``no`` booleans,
  ``null``/``~``, dates).

Every failure is the caller's error class with one line ``<file>: <what is wrong> (allowed: …)``.
"""

from __future__ import annotations

import hashlib
import re
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from dynarm_cli.config.values import literal, one_line
from dynarm_cli.errors import DynarmError

__all__ = [
    "MAX_YAML_BYTES",
    "MAX_YAML_VALUES",
    "ConfigDumper",
    "ConfigLoader",
    "PyConfigLoader",
    "YamlDocument",
    "dump_yaml",
    "parse_yaml",
    "read_yaml",
]

#: Largest configuration file dynarm reads [bytes] (4 MiB; the shipped files are a few kB).
MAX_YAML_BYTES = 4 * 1024 * 1024
#: Most values a document may hold once its aliases are expanded (a few hundred in the shipped
#: files); guards against a small file whose nested aliases expand exponentially, or recursively.
MAX_YAML_VALUES = 1_000_000

ErrorFactory = Callable[[str], DynarmError]
"""An error class (or factory) taking the one-line message."""

_INT_TAG = "tag:yaml.org,2002:int"
_FLOAT_TAG = "tag:yaml.org,2002:float"
#: YAML 1.2 core schema integers: decimal, 0o octal, 0x hexadecimal.
_INT_12 = re.compile(r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$")
#: YAML 1.2 core schema floats (a plain integer matches too, but the integer rule comes first).
_FLOAT_12 = re.compile(
    r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
    r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"
)
_NUMBER_FIRST = list("-+0123456789")

if TYPE_CHECKING:
    _SafeLoader = yaml.SafeLoader
else:  # libyaml's parser where available; the constructor and resolver stay PyYAML's
    _SafeLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def _yaml12_resolvers(
    base: dict[Any, list[tuple[str, re.Pattern[str]]]],
) -> dict[Any, list[tuple[str, re.Pattern[str]]]]:
    """``base`` implicit resolvers with the YAML 1.1 int/float rules replaced by YAML 1.2's."""
    out = {
        first: [(tag, rx) for tag, rx in rules if tag not in (_INT_TAG, _FLOAT_TAG)]
        for first, rules in base.items()
    }
    for first in _NUMBER_FIRST:
        out.setdefault(first, []).append((_INT_TAG, _INT_12))
    for first in [*_NUMBER_FIRST, "."]:
        out.setdefault(first, []).append((_FLOAT_TAG, _FLOAT_12))
    return out


def _construct_int(loader: yaml.SafeLoader, node: yaml.ScalarNode) -> int:
    """A YAML 1.2 integer: optional sign, then decimal digits, ``0o`` octal or ``0x`` hex."""
    text = str(loader.construct_scalar(node))
    sign, body = (-1, text[1:]) if text.startswith("-") else (1, text.removeprefix("+"))
    if body.startswith("0o"):
        return sign * int(body[2:], 8)
    if body.startswith("0x"):
        return sign * int(body[2:], 16)
    return sign * int(body)


_MERGE_TAG = "tag:yaml.org,2002:merge"


def _reject_duplicate_keys(loader: yaml.SafeLoader, node: yaml.MappingNode, deep: bool) -> None:
    """Raise a ``ConstructorError`` naming the first explicit key given twice in ``node``."""
    seen: set[object] = set()
    for key_node, _value_node in node.value:
        if key_node.tag == _MERGE_TAG:
            continue
        key = loader.construct_object(key_node, deep=deep)
        try:
            duplicate = key in seen
        except TypeError:  # unhashable; the base class reports it
            continue
        if duplicate:
            raise yaml.constructor.ConstructorError(
                "while constructing a mapping",
                node.start_mark,
                f"found duplicate key {literal(key)}",
                key_node.start_mark,
            )
        seen.add(key)


def _construct_unique_mapping(
    loader: yaml.SafeLoader, node: yaml.MappingNode, deep: bool = False
) -> dict[Hashable, Any]:
    """Construct a mapping, rejecting an explicit key given twice (``<<`` merges may override).

    Without a merge, a duplicate shows as fewer keys than pairs, so the key-by-key search runs
    only then (the robot file is read often).
    """
    if any(key_node.tag == _MERGE_TAG for key_node, _ in node.value):
        _reject_duplicate_keys(loader, node, deep)
        return yaml.constructor.SafeConstructor.construct_mapping(loader, node, deep=deep)
    pairs = len(node.value)
    mapping = yaml.constructor.SafeConstructor.construct_mapping(loader, node, deep=deep)
    if len(mapping) != pairs:
        _reject_duplicate_keys(loader, node, deep)
    return mapping


class ConfigLoader(_SafeLoader):
    """The safe loader of every config file: YAML 1.2 numbers, duplicate keys rejected.

    Built on libyaml's parser where PyYAML has it; :class:`PyConfigLoader` is the same in pure
    Python (its error messages are more precise, so a failing file is parsed again with it).
    """

    yaml_implicit_resolvers = _yaml12_resolvers(_SafeLoader.yaml_implicit_resolvers)
    construct_mapping = _construct_unique_mapping


class PyConfigLoader(yaml.SafeLoader):
    """:class:`ConfigLoader` on PyYAML's pure-Python parser."""

    yaml_implicit_resolvers = _yaml12_resolvers(yaml.SafeLoader.yaml_implicit_resolvers)
    construct_mapping = _construct_unique_mapping


ConfigLoader.add_constructor(_INT_TAG, _construct_int)
PyConfigLoader.add_constructor(_INT_TAG, _construct_int)


class ConfigDumper(yaml.SafeDumper):
    """SafeDumper that quotes every string :class:`ConfigLoader` would read as a number.

    It keeps the YAML 1.1 rules and adds the YAML 1.2 ones, so a string such as ``1e3`` is written
    ``'1e3'`` and reads back as a string with either loader.
    """


for _first in _NUMBER_FIRST:
    ConfigDumper.add_implicit_resolver(_INT_TAG, _INT_12, [_first])
for _first in [*_NUMBER_FIRST, "."]:
    ConfigDumper.add_implicit_resolver(_FLOAT_TAG, _FLOAT_12, [_first])


def dump_yaml(data: object) -> str:
    """Block-style YAML of plain data, keys in insertion order, readable by :func:`parse_yaml`."""
    return yaml.dump(data, Dumper=ConfigDumper, sort_keys=False, default_flow_style=None)


@dataclass(frozen=True)
class YamlDocument:
    """A configuration file as read.

    Attributes:
        data: the parsed document (``None`` for an empty file).
        text: the decoded text.
        sha256: hex sha256 digest of the file bytes.
        path: the file.
        source: the file as named in error messages.
    """

    data: object
    text: str
    sha256: str
    path: Path
    source: str


def _yaml_message(exc: BaseException) -> str:
    """One-line description of a YAML parse failure, with its 1-based line and column."""
    if isinstance(exc, yaml.MarkedYAMLError):
        parts = [p for p in (exc.context, exc.problem) if p]
        text = ": ".join(parts) if parts else "parse error"
        mark = exc.problem_mark or exc.context_mark
        if mark is not None:
            text += f", line {mark.line + 1}, column {mark.column + 1}"
        return text
    if isinstance(exc, RecursionError):
        return "nesting too deep"
    if isinstance(exc, ValueError) and "integer string conversion" in str(exc):
        return "integer literal with too many digits"
    return " ".join(str(exc).split()) or type(exc).__name__


#: What a YAML parse can raise on bad input. ValueError: e.g. an integer longer than Python's
#: int/str conversion limit, a bad date.
_PARSE_ERRORS = (yaml.YAMLError, ValueError, TypeError, OverflowError, RecursionError)


def _count_values(data: object, limit: int) -> int:
    """Number of values in ``data`` with shared (aliased) parts counted each time, up to ``limit``."""
    count = 0
    stack = [data]
    while stack and count <= limit:
        item = stack.pop()
        count += 1
        if isinstance(item, dict):
            stack.extend(item.keys())
            stack.extend(item.values())
        elif isinstance(item, list):
            stack.extend(item)
    return count


def parse_yaml(text: str, source: str, *, error: ErrorFactory) -> object:
    """Parse YAML text with :class:`ConfigLoader`; any failure is one ``error`` line.

    Args:
        text: the YAML text.
        source: names the text in the message (a file name).
        error: the error class of the caller (e.g. ``ScenarioError``).
    """
    try:
        data = yaml.load(text, Loader=ConfigLoader)  # a SafeLoader subclass: safe
    except _PARSE_ERRORS as exc:
        problem = exc
    else:
        # Without an anchor (&name) there is no alias to expand.
        if "&" in text and _count_values(data, MAX_YAML_VALUES) > MAX_YAML_VALUES:
            raise error(
                one_line(
                    f"{source}: not valid YAML: its aliases (*name) expand to more than "
                    f"{MAX_YAML_VALUES} values, or refer to themselves (allowed: at most "
                    f"{MAX_YAML_VALUES} values, no recursive alias)"
                )
            )
        return data
    if _SafeLoader is not yaml.SafeLoader:  # libyaml parsed it
        try:  # libyaml's messages are terse: take the pure-Python parser's for the same failure
            yaml.load(text, Loader=PyConfigLoader)  # a SafeLoader subclass: safe
        except _PARSE_ERRORS as exc:
            problem = exc
    raise error(one_line(f"{source}: not valid YAML: {_yaml_message(problem)}")) from None


def _size_text(size: int) -> str:
    """``4 MiB`` for whole MiB, else ``1234 bytes``."""
    mib = 1024 * 1024
    return f"{size // mib} MiB" if size and size % mib == 0 else f"{size} bytes"


def read_yaml(
    path: Path,
    *,
    kind: str,
    error: ErrorFactory,
    max_bytes: int = MAX_YAML_BYTES,
) -> YamlDocument:
    """Read, decode and parse a configuration file.

    Args:
        path: the file.
        kind: what the file should be, for messages (``"scenario"`` -> "path to a scenario YAML
            file").
        error: the error class of the caller.
        max_bytes: size bound [bytes].

    Raises:
        DynarmError: (``error``) missing, a directory, unreadable, over ``max_bytes``, not UTF-8 or
            not valid YAML; one line naming the file.
    """
    path = Path(path)
    source = str(path)

    def fail(message: str) -> DynarmError:
        return error(one_line(f"{source}: {message}"))

    wanted = f"path to a {kind} YAML file"
    try:
        with path.open("rb") as stream:
            raw = stream.read(max_bytes + 1)
    except FileNotFoundError:
        raise fail(f"file not found (allowed: {wanted})") from None
    except IsADirectoryError:
        raise fail(f"is a directory (allowed: {wanted})") from None
    except OSError as exc:
        raise fail(f"cannot read file: {exc.strerror or exc}") from None
    if len(raw) > max_bytes:
        raise fail(
            f"file is larger than the {_size_text(max_bytes)} limit of a config file "
            f"(allowed: a {kind} YAML file of at most {max_bytes} bytes)"
        )
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise fail(f"not UTF-8 text (invalid byte at offset {exc.start})") from None
    data = parse_yaml(text, source, error=error)
    return YamlDocument(
        data=data,
        text=text,
        sha256=hashlib.sha256(raw).hexdigest(),
        path=path,
        source=source,
    )
