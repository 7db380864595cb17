"""Robot description files: a URDF, or a xacro file expanded (once) into one.

A file is expanded through the PyPI ``xacro`` package when its name ends in ``.xacro`` or its text
declares the xacro namespace (``xmlns:xacro``); any other file is read as URDF text. Xacro
arguments (``k:=v`` on the command line, ``xacro_args`` in a robot file) must be declared by an
``<xacro:arg>`` of the file or one of its includes. Every problem xacro reports (missing file or
include, unknown or unset argument, undefined property or macro, bad XML, a ``$(find …)`` without
ROS) becomes a one-line :class:`~dynarm_cli.errors.RobotModelError` naming the file. xacro's own
warnings are captured, never printed (:attr:`RobotDescription.warnings`).
"""

from __future__ import annotations

import contextlib
import io
import re
import threading
import xml.dom.minidom
import xml.parsers.expat
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

from dynarm_cli.errors import RobotModelError

_ARG_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_XACRO_LOCK = threading.Lock()


@dataclass(frozen=True)
class RobotDescription:
    """The URDF text of a robot description file, after xacro expansion when it is a xacro file."""

    path: Path  # the file as given (absolute)
    urdf_xml: str  # URDF text
    expanded: bool  # True when xacro produced ``urdf_xml``
    xacro_args: tuple[tuple[str, str], ...]  # the arguments passed, in the order given
    warnings: tuple[str, ...]  # xacro's warnings (one line each)


def is_xacro_file(path: Path, text: str) -> bool:
    """A name ending in ``.xacro``, or a text declaring the xacro XML namespace."""
    return path.name.endswith(".xacro") or "xmlns:xacro" in text


def parse_xacro_args(items: Iterable[str], source: str = "--arg") -> dict[str, str]:
    """``["k:=v", …]`` → ``{k: v}``; a malformed item or a repeated name is an error."""
    args: dict[str, str] = {}
    for item in items:
        name, sep, value = item.partition(":=")
        name = name.strip()
        if not sep or not _ARG_NAME.match(name):
            raise RobotModelError(
                f"{source} {item}: not a xacro argument (allowed: NAME:=VALUE, NAME a letter or _ "
                "followed by letters, digits or _)"
            )
        if name in args:
            raise RobotModelError(f"{source} {item}: argument {name} given twice")
        args[name] = value
    return args


def load_robot_description(
    path: Path, xacro_args: Mapping[str, str] | None = None
) -> RobotDescription:
    """Read ``path`` as URDF, or expand it with xacro and ``xacro_args``.

    Args:
        path: URDF or xacro file.
        xacro_args: xacro argument values by name; only allowed for a xacro file.

    Raises:
        RobotModelError: missing file, arguments for a plain URDF, or any xacro error (one line,
            naming the file).
    """
    path = Path(path).resolve()
    args = dict(xacro_args or {})
    if not path.is_file():
        what = "is a directory, not a robot description file" if path.is_dir() else "file not found"
        raise RobotModelError(f"{path}: {what}")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise RobotModelError(f"{path}: cannot read: {exc}") from exc
    if not is_xacro_file(path, text):
        if args:
            raise RobotModelError(
                f"{path}: xacro arguments {', '.join(args)} given, but the file is plain URDF "
                "(a xacro file ends in .xacro or declares xmlns:xacro)"
            )
        return RobotDescription(path, text, False, (), ())
    xml_text, warnings = _expand(path, args)
    return RobotDescription(path, xml_text, True, tuple(args.items()), warnings)


def _expand(path: Path, args: dict[str, str]) -> tuple[str, tuple[str, ...]]:
    import xacro  # light, but only needed for xacro files

    stderr = io.StringIO()
    # xacro keeps its state (file and macro stacks, includes, arguments) in module globals.
    with _XACRO_LOCK:
        first_include = len(xacro.all_includes)
        try:
            with contextlib.redirect_stderr(stderr):
                doc = xacro.process_file(str(path), mappings=dict(args), verbosity=0)
        except xacro.XacroException as exc:
            raise RobotModelError(f"{path}: xacro: {_one_line(str(exc))}{_where(path)}") from exc
        except xml.parsers.expat.ExpatError as exc:
            where = _current_file(path)
            inside = "" if where == path else f" (in {where})"
            raise RobotModelError(f"{path}: xacro: not well-formed XML{inside}: {exc}") from exc
        finally:
            included = [Path(p) for p in xacro.all_includes[first_include:]]
            del xacro.all_includes[first_include:]
    files = [path, *included]
    declared = _declared_args(files)
    unknown = [name for name in args if name not in declared]
    if unknown:
        allowed = ", ".join(sorted(declared)) or "none declared"
        raise RobotModelError(
            f"{path}: xacro argument {unknown[0]} is not declared by an <xacro:arg> of the file "
            f"(allowed: {allowed})"
        )
    warnings = tuple(line.strip() for line in stderr.getvalue().splitlines() if line.strip())
    return str(doc.toxml()), warnings


def _one_line(text: str) -> str:
    return " ".join(text.split())


def _current_file(top: Path) -> Path:
    import xacro

    stack = [f for f in (xacro.filestack or []) if f]
    return Path(stack[-1]).resolve() if stack else top


def _where(top: Path) -> str:
    """`` (in macro m, file inc.xacro)`` context of a xacro error, empty when at the top level."""
    import xacro

    parts = []
    # xacro leaves the macros being instantiated on its stack when one fails (innermost last).
    stack = [m for m in (xacro.macrostack or []) if getattr(m, "body", None) is not None]
    if stack:
        parts.append(f"macro {stack[-1].body.getAttribute('name')}")
    where = _current_file(top)
    if where != top:
        parts.append(f"file {where}")
    return f" (in {', '.join(parts)})" if parts else ""


def _declared_args(files: Iterable[Path]) -> set[str]:
    """Names of the ``<xacro:arg>`` elements of ``files`` (already parsed once by xacro)."""
    names: set[str] = set()
    for f in files:
        try:
            doc = xml.dom.minidom.parse(str(f))
        except (OSError, xml.parsers.expat.ExpatError):  # pragma: no cover - xacro read it
            continue
        names.update(e.getAttribute("name") for e in doc.getElementsByTagName("xacro:arg"))
    return names
