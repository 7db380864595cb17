"""Output paths checked before any work: one function, :func:`check_output`, for every command.

A command that writes calls :func:`check_output` once with its output path (``-o`` or the
default) and the kind of output it writes, before it loads a robot, plans or simulates. Every
problem is one :class:`~dynarm_cli.errors.OutputPathError` naming the path, what is wrong and
what is allowed:

* ``"dir"`` — a folder of results (plan, simulate, run, report, analyze, sweep, tune, init): an
  existing directory, or a path whose missing folders can be created;
* ``"file"`` — one file (export to CSV / Parquet / ROS 1 bag, robot import): a path that is not a
  directory or a device; an existing regular file is replaced atomically;
* ``"new_dir"`` — a folder that must not exist yet (export to a ROS 2 bag, which is a folder).

Writability is tested, not guessed from permission bits (the tests and many containers run as
root, which passes every ``os.access`` check): a probe file is created and removed in the
directory itself, or in its nearest existing ancestor when folders are still to be created.
Nothing else is created, so a rejected path leaves nothing behind.
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
import tempfile
from pathlib import Path
from typing import Literal

from dynarm_cli.errors import OutputPathError

__all__ = ["OutputKind", "check_output"]

OutputKind = Literal["dir", "file", "new_dir"]

_ALLOWED: dict[str, str] = {
    "dir": "an existing writable directory, or a new path under one",
    "file": "a regular file, which is replaced, or a new file in a writable directory",
    "new_dir": "a path that does not exist yet, in a writable directory",
}


def _kind_of(mode: int) -> str:
    """What a non-directory, non-regular file is, in words."""
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISFIFO(mode):
        return "a named pipe"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def _probe(directory: Path) -> str | None:
    """Why ``directory`` cannot take a new file, or ``None`` when a probe file could be made."""
    try:
        fd, name = tempfile.mkstemp(prefix=".dynarm-probe.", suffix=".tmp", dir=directory)
    except OSError as err:
        return _reason(err)
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(name)
    return None


def _reason(err: OSError) -> str:
    """``strerror (ERRNO)`` of an OS error, e.g. ``Read-only file system (EROFS)``."""
    code = errno.errorcode.get(err.errno or 0, str(err.errno))
    return f"{err.strerror or err} ({code})"


def _nearest_existing(path: Path) -> Path:
    """``path`` or its nearest ancestor that exists (``.`` for a relative path at worst)."""
    current = path
    while not os.path.lexists(current):
        parent = current.parent
        if parent == current:  # pragma: no cover - the root always exists
            break
        current = parent
    return current


def _check_parent(path: Path, allowed: str) -> None:
    """The folders above a new ``path`` exist as directories or can be created, and take files."""
    base = _nearest_existing(path.parent)
    if not base.is_dir():
        raise OutputPathError(path, f"{base} is a file, not a directory", allowed)
    why = _probe(base)
    if why is not None:
        raise OutputPathError(path, f"cannot create files in {base}: {why}", allowed)


def check_output(path: Path, kind: OutputKind) -> Path:
    """Check that ``path`` can receive an output of ``kind``; return it unchanged.

    Args:
        path: the output path, as the user gave it (or the command's default).
        kind: ``"dir"``, ``"file"`` or ``"new_dir"`` (see the module docstring).

    Raises:
        OutputPathError: the path exists as the wrong kind of file, a file sits where a folder
            is needed, or the directory (or its nearest existing ancestor) does not take new
            files (read-only file system, ``/proc``, no permission).
    """
    path = Path(path)
    allowed = _ALLOWED[kind]
    try:
        info = path.stat()
    except FileNotFoundError:
        _check_parent(path, allowed)
        return path
    except NotADirectoryError:
        _check_parent(path, allowed)  # raises: an ancestor is a file
        return path  # pragma: no cover
    except OSError as err:
        raise OutputPathError(path, f"cannot be inspected: {_reason(err)}", allowed) from err
    mode = info.st_mode
    if kind == "new_dir":
        raise OutputPathError(path, "exists", allowed)
    if kind == "dir":
        if not stat.S_ISDIR(mode):
            what = "a file" if stat.S_ISREG(mode) else _kind_of(mode)
            raise OutputPathError(path, f"is {what}, not a directory", allowed)
        why = _probe(path)
        if why is not None:
            raise OutputPathError(path, f"cannot create files in it: {why}", allowed)
        return path
    if stat.S_ISDIR(mode):
        raise OutputPathError(path, "is a directory, not a file", allowed)
    if not stat.S_ISREG(mode):
        raise OutputPathError(path, f"is {_kind_of(mode)}, not a regular file", allowed)
    _check_parent(path, allowed)
    return path
