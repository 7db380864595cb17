"""Atomic file output: write to a temporary file next to the target, rename on success.

Every output of dynarm goes through :func:`create_temp` and :func:`commit` (or the
:func:`atomic_write` context manager built on them):

* temporary files are named ``.<name>.<pid>.<random>.tmp`` in the target's directory;
* creating one first removes the temporary files of processes that no longer run
  (:func:`remove_stale_temps`: a killed run's ``.sim.mcap.<pid>.<rand>.tmp``), so a directory
  never collects them;
* the rename (and the removal on failure) is a critical section
  (:func:`~dynarm_cli.interrupts.deferred_signals`): an interrupt never leaves a temporary file;
* :func:`recorded_outputs` lists the files committed while it is active (the CLI says which
  complete files an interrupted command had written).
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import secrets
import shutil
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from dynarm_cli.errors import OutputPathError, OutputWriteError
from dynarm_cli.interrupts import deferred_signals

#: Suffix of every temporary file :func:`atomic_write` creates.
TEMP_SUFFIX = ".tmp"

#: OS errors that mean "the output cannot be written" whichever file they name: full disk, quota,
#: read-only file system, file too large, I/O error.
WRITE_ERRNOS: frozenset[int] = frozenset(
    {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EFBIG, errno.EIO}
)

#: ``.<name>.<pid>.<8 hex>.tmp``: the name of a temporary file, with its writer's process id.
TEMP_NAME = re.compile(r"^\..+\.(?P<pid>[0-9]+)\.[0-9a-f]{8}" + re.escape(TEMP_SUFFIX) + r"$")


@dataclass(frozen=True)
class Committed:
    """A file renamed into place: its path and whether it is a partial output."""

    path: Path
    partial: bool


_journals: list[list[Committed]] = []


def write_error(path: Path, err: OSError) -> OutputWriteError:
    """The one-line error of a failed write of ``path`` (``strerror (ERRNO)``)."""
    code = errno.errorcode.get(err.errno or 0, str(err.errno))
    return OutputWriteError(path, f"{err.strerror or err} ({code})")


def is_write_error(err: BaseException, tmp: Path | None = None) -> bool:
    """Whether ``err`` is an OS error of writing (see :data:`WRITE_ERRNOS`) or names ``tmp``."""
    if not isinstance(err, OSError):
        return False
    if err.errno in WRITE_ERRNOS:
        return True
    return tmp is not None and err.filename is not None and str(err.filename) == str(tmp)


def temp_path_for(path: Path) -> Path:
    """A fresh hidden temporary path in ``path``'s directory (``.<name>.<pid>.<random>.tmp``)."""
    return path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}{TEMP_SUFFIX}")


def process_running(pid: int) -> bool:
    """Whether a process with this id exists on this host (a zombie counts as running)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    except OSError:  # pragma: no cover - e.g. pid out of range
        return False
    return True


def remove_stale_temps(directory: Path) -> list[Path]:
    """Remove the temporary files (or directories) in ``directory`` whose writer process is gone.

    A temporary name carries its writer's process id (:data:`TEMP_NAME`); one whose process no
    longer runs on this host can only be the leftover of a killed run. Files of running
    processes, this one included, are kept. The check is by process id on this host: a
    directory written at the same time by processes of several hosts is not supported.

    Returns:
        The paths removed.
    """
    removed: list[Path] = []
    try:
        entries = list(os.scandir(directory))
    except OSError:
        return removed
    me = os.getpid()
    for entry in entries:
        match = TEMP_NAME.match(entry.name)
        if match is None:
            continue
        pid = int(match["pid"])
        if pid == me or process_running(pid):
            continue
        path = Path(entry.path)
        with contextlib.suppress(OSError):
            if entry.is_dir(follow_symlinks=False):
                shutil.rmtree(path)
            else:
                path.unlink()
            removed.append(path)
    return removed


def check_replaceable(path: Path) -> None:
    """Refuse a target that is there and is not a regular file (nor a link to one).

    Raises:
        OutputPathError: ``path`` is a directory, a device such as ``/dev/null`` or a named
            pipe: renaming a file onto it would replace it (as root: ``/dev/null`` itself).
    """
    if os.path.lexists(path) and not (path.is_file() or path.is_symlink()):
        raise OutputPathError(
            path, "exists and is not a regular file", "a regular file, which is replaced"
        )


def create_temp(path: Path, *, directory: bool = False) -> Path:
    """Create (empty, usual umask permissions) and return a temporary file for ``path``.

    The parent directory is created when missing, and stale temporary files of dead processes
    in it are removed first (:func:`remove_stale_temps`).

    Args:
        path: the final path the temporary file will be committed to.
        directory: create a temporary directory instead (a ROS 2 bag is a directory).

    Raises:
        OutputWriteError: the folder or the temporary file cannot be created.
    """
    path = Path(path)
    try:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except FileExistsError as err:  # a file where a folder is needed
            raise NotADirectoryError(errno.ENOTDIR, os.strerror(errno.ENOTDIR)) from err
    except OSError as err:
        raise write_error(path, err) from err
    remove_stale_temps(path.parent)
    tmp = temp_path_for(path)
    try:
        with deferred_signals():
            if directory:
                tmp.mkdir()
            else:
                fd = os.open(tmp, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666)
                os.close(fd)
    except BaseException as exc:  # an interrupt held during the creation is raised at its end
        discard(tmp)
        if isinstance(exc, OSError):
            raise write_error(path, exc) from exc
        raise
    return tmp


def commit(tmp: Path, path: Path, *, partial: bool = False) -> None:
    """Rename ``tmp`` to ``path`` in one ``os.replace`` and record it (:func:`recorded_outputs`).

    Args:
        tmp: the written temporary file.
        path: its final path.
        partial: the file is a partial output (a log kept after a failure or an interrupt).
    """
    with deferred_signals():
        os.replace(tmp, path)
        for journal in _journals:
            journal.append(Committed(Path(path), partial))


def discard(tmp: Path) -> None:
    """Remove a temporary file or directory (no error when it is gone)."""
    with deferred_signals():
        if tmp.is_dir() and not tmp.is_symlink():
            shutil.rmtree(tmp, ignore_errors=True)
        else:
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()


def record_committed(entries: list[Committed]) -> None:
    """Record files another process committed for this one (a worker's run, see
    :mod:`dynarm_cli.sweep.suite_pool`) as :func:`commit` records its own."""
    for journal in _journals:
        journal.extend(entries)


@contextlib.contextmanager
def recorded_outputs() -> Iterator[list[Committed]]:
    """Collect every file :func:`commit` renames into place while the block runs, in order."""
    journal: list[Committed] = []
    _journals.append(journal)
    try:
        yield journal
    finally:
        _journals.remove(journal)


@contextlib.contextmanager
def atomic_write(path: Path) -> Iterator[Path]:
    """Yield a temporary path in ``path``'s directory; rename it to ``path`` on success.

    The temporary file exists (empty, created with the usual umask permissions) when the body
    starts; the body writes to it and closes it. On a normal exit it replaces ``path`` in one
    ``os.replace`` (readers never see a half-written file); on an exception (an interrupt
    included) it is removed and the exception propagates. The parent directory is created when
    missing.

    Args:
        path: final file path.

    Yields:
        The temporary path to write to.

    Raises:
        OutputPathError: ``path`` exists and is not a regular file (a directory, a device such
            as ``/dev/null``, a named pipe): renaming onto it would replace it.
        OutputWriteError: creating the folder or the temporary file, writing it (an OS error of
            :data:`WRITE_ERRNOS`, or one naming the temporary file) or renaming it failed; the
            temporary file is gone and ``path`` is untouched.
    """
    path = Path(path)
    check_replaceable(path)
    tmp = create_temp(path)
    try:
        yield tmp
        commit(tmp, path)
    except BaseException as exc:
        discard(tmp)
        if is_write_error(exc, tmp):
            raise write_error(path, exc) from exc  # type: ignore[arg-type]
        raise
