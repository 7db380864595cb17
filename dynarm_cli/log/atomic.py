"""Atomic file output: write to a temporary file next to the target, rename on success."""

from __future__ import annotations

import contextlib
import errno
import os
import secrets
from collections.abc import Iterator
from pathlib import Path

from dynarm_cli.errors import OutputPathError, OutputWriteError

#: Suffix of every temporary file :func:`atomic_write` creates.
TEMP_SUFFIX = ".tmp"

#: OS errors that mean "the output cannot be written" whichever file they name: full disk, quota,
#: read-only file system, file too large, I/O error.
WRITE_ERRNOS: frozenset[int] = frozenset(
    {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EFBIG, errno.EIO}
)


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
    """A fresh hidden temporary path in ``path``'s directory (``.<name>.<random>.tmp``)."""
    return path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}{TEMP_SUFFIX}")


@contextlib.contextmanager
def atomic_write(path: Path) -> Iterator[Path]:
    """Yield a temporary path in ``path``'s directory; rename it to ``path`` on success.

    The temporary file exists (empty, created with the usual umask permissions) when the body
    starts; the body writes to it and closes it. On a normal exit it replaces ``path`` in one
    ``os.replace`` (readers never see a half-written file); on an exception it is removed and
    the exception propagates. The parent directory is created when missing.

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
    if os.path.lexists(path) and not (path.is_file() or path.is_symlink()):
        # os.replace would put a regular file in place of a device (as root: /dev/null itself)
        raise OutputPathError(
            path, "exists and is not a regular file", "a regular file, which is replaced"
        )
    tmp = temp_path_for(path)
    try:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except FileExistsError as err:  # a file where a folder is needed
            raise NotADirectoryError(errno.ENOTDIR, os.strerror(errno.ENOTDIR)) from err
        fd = os.open(tmp, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666)
        os.close(fd)
    except OSError as err:
        raise write_error(path, err) from err
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        if is_write_error(exc, tmp):
            raise write_error(path, exc) from exc  # type: ignore[arg-type]
        raise
