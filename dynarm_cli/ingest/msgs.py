"""Message types for decoding bags without ROS: rosbags typestores plus custom definitions.

A type is resolved, in this order, from

1. the definition the bag itself stores for the connection (ROS 1 bags always carry one; ROS 2
   MCAP bags and Iron+ sqlite3 bags usually do; Humble sqlite3 bags never do),
2. rosbags' standard store of the bag's ROS version (ROS 1 Noetic or ROS 2 Humble),
3. ``.msg`` files in the user's ``--msg-dir`` directories, then in the directory dynarm ships
   (:data:`SHIPPED_MSG_DIR`, which holds ``spinal/msg/FourAxisCommand.msg``).

Nested types are resolved the same way. Type names are ROS 2 style (``pkg/msg/Name``); rosbags
normalises ROS 1 names (``pkg/Name``) on reading.

A ``.msg`` directory is searched recursively; the package of ``<...>/<pkg>/msg/<Name>.msg`` is
``<pkg>``, the package of any other ``<...>/<pkg>/<Name>.msg`` is its parent directory name.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rosbags.interfaces import Connection, MessageDefinitionFormat, Nodetype
from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from dynarm_cli.ingest.errors import UnknownMessageTypeError
from dynarm_cli.resources import msg_dir

#: Directory of the ``.msg`` files dynarm ships (``<pkg>/msg/<Name>.msg``).
SHIPPED_MSG_DIR = msg_dir()

#: rosbags store used for each ROS version.
BASE_STORES: dict[int, Stores] = {1: Stores.ROS1_NOETIC, 2: Stores.ROS2_HUMBLE}

Typedef = tuple[list[Any], list[tuple[str, Any]]]

_IDL_SEP = "=" * 80 + "\n"


def base_store(ros_version: int) -> Typestore:
    """rosbags' standard store for ``ros_version`` (1: Noetic, 2: Humble)."""
    return get_typestore(BASE_STORES[ros_version])


def msg_type_name(path: Path) -> str:
    """``pkg/msg/Name`` of a ``.msg`` file from its location (see the module docstring)."""
    parent = path.parent
    pkg = parent.parent.name if parent.name == "msg" else parent.name
    return f"{pkg}/msg/{path.stem}"


def find_msg_files(dirs: Iterable[Path]) -> dict[str, Path]:
    """Every ``.msg`` file under ``dirs`` by type name; earlier directories win."""
    found: dict[str, Path] = {}
    for d in dirs:
        d = Path(d)
        if not d.is_dir():
            continue
        for path in sorted(d.rglob("*.msg")):
            found.setdefault(msg_type_name(path), path)
    return found


def parse_connection_definition(connection: Connection) -> dict[str, Typedef]:
    """Types defined by the message definition stored with ``connection`` (may be empty).

    Raises:
        UnknownMessageTypeError: the stored definition does not parse.
    """
    fmt = connection.msgdef.format
    text = connection.msgdef.data
    if fmt == MessageDefinitionFormat.NONE or not text.strip():
        return {}
    try:
        if fmt == MessageDefinitionFormat.MSG:
            return dict(get_types_from_msg(text, connection.msgtype))
        out: dict[str, Typedef] = {}
        if text.startswith(f"{_IDL_SEP}IDL: "):
            for part in text.split(_IDL_SEP)[1:]:
                _hdr, idl = part.split("\n", 1)
                out.update(get_types_from_idl(idl))
        else:
            out.update(get_types_from_idl(text))
        return out
    except Exception as exc:
        raise UnknownMessageTypeError(
            f"topic {connection.topic}: the bag's definition of {connection.msgtype} does not "
            f"parse ({type(exc).__name__}: {str(exc).strip()})".replace("\n", " ")
        ) from exc


def _references(typedef: Typedef) -> list[str]:
    """Message types a definition's fields refer to."""
    out: list[str] = []

    def walk(desc: Any) -> None:
        kind, detail = desc
        if kind == Nodetype.NAME:
            out.append(str(detail))
        elif kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            walk(detail[0])

    for _name, desc in typedef[1]:
        walk(desc)
    return out


@dataclass
class TypeResolution:
    """Result of :func:`resolve_types`.

    Attributes:
        store: typestore with every resolved type registered.
        sources: where each type came from: ``"bag"``, ``"store"`` (rosbags' standard store)
            or the path of the ``.msg`` file.
        missing: unresolved type → the types or topics that need it.
    """

    store: Typestore
    sources: dict[str, str] = field(default_factory=dict)
    missing: dict[str, list[str]] = field(default_factory=dict)


def resolve_types(
    ros_version: int,
    connections: Sequence[Connection],
    needed: Iterable[Connection],
    msg_dirs: Sequence[Path] = (),
) -> TypeResolution:
    """A typestore that can decode every connection of ``needed``.

    Args:
        ros_version: 1 or 2 (picks the standard store, see :data:`BASE_STORES`).
        connections: every connection of the bag (their stored definitions are used).
        needed: the connections that will be decoded.
        msg_dirs: user ``.msg`` directories, searched before :data:`SHIPPED_MSG_DIR`.

    Returns:
        The store, each type's source, and the types that could not be resolved (empty when
        everything resolved).

    Raises:
        UnknownMessageTypeError: a definition stored in the bag does not parse.
    """
    from_bag: dict[str, Typedef] = {}
    for conn in connections:
        for name, typedef in parse_connection_definition(conn).items():
            from_bag.setdefault(name, typedef)
    base = base_store(ros_version)
    msg_files = find_msg_files([*msg_dirs, SHIPPED_MSG_DIR])
    from_files: dict[str, Typedef] = {}

    def lookup(name: str) -> tuple[Typedef, str] | None:
        if name in from_bag:
            return from_bag[name], "bag"
        if name in base.fielddefs:
            return base.fielddefs[name], "store"
        if name in from_files:
            return from_files[name], str(msg_files[name])
        if name in msg_files:
            path = msg_files[name]
            try:
                parsed = get_types_from_msg(path.read_text(encoding="utf-8"), name)
            except Exception as exc:
                raise UnknownMessageTypeError(
                    f"{path}: cannot parse the definition of {name} ({type(exc).__name__}: "
                    f"{str(exc).strip()})".replace("\n", " ")
                ) from exc
            from_files.update(parsed)
            return from_files[name], str(path)
        return None

    result = TypeResolution(store=get_typestore(Stores.EMPTY))
    collected: dict[str, Typedef] = {}
    pending: list[tuple[str, str]] = [(c.msgtype, f"topic {c.topic}") for c in needed]
    while pending:
        name, wanted_by = pending.pop()
        if name in collected:
            continue
        if name in result.missing:
            if wanted_by not in result.missing[name]:
                result.missing[name].append(wanted_by)
            continue
        found = lookup(name)
        if found is None:
            result.missing[name] = [wanted_by]
            continue
        typedef, source = found
        collected[name] = typedef
        result.sources[name] = source
        pending.extend((ref, f"type {name}") for ref in _references(typedef))
    if collected and not result.missing:
        result.store.register(collected)
    return result


def missing_type_message(missing: dict[str, list[str]], msg_dirs: Sequence[Path]) -> str:
    """One-line error text naming the unresolved types, who needs them and how to provide them."""
    parts = [f"{name} (needed by {', '.join(sorted(by))})" for name, by in sorted(missing.items())]
    searched = ", ".join(str(d) for d in [*msg_dirs, SHIPPED_MSG_DIR])
    first = sorted(missing)[0]
    pkg, _, msg = first.split("/", 2)
    return (
        f"no message definition for {'; '.join(parts)}: the bag does not store it, rosbags' "
        f"standard types lack it and no .msg file was found in {searched}; provide it with "
        f"--msg-dir DIR holding DIR/{pkg}/msg/{msg}.msg"
    )
