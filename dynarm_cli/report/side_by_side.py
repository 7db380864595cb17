"""Write two report files at once: one in a forked process, one here (``report.html`` beside
``report.pdf``: the figures are drawn once, then rendered to SVG and to PDF on two cores).

The forked process starts with the drawn figures (fork copies them; nothing is pickled). Its file
is recorded here as if written here (:func:`~dynarm_cli.log.atomic.record_committed`). When it
fails, its writer runs again here, so an error is raised here as a serial run would raise it;
an interrupt stops it and removes its temporary file. On one core, or without ``fork``, both
run here in turn.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
from collections.abc import Callable
from pathlib import Path

from dynarm_cli.log.atomic import Committed, record_committed, remove_stale_temps

#: Bound [s] on the wait for a terminated writer to exit before it is killed.
TERMINATE_TIMEOUT = 0.5


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _child(write: Callable[[], None]) -> None:
    """Body of the forked writer: exit status 0 when ``write`` returned."""
    try:
        write()
    except BaseException:
        os._exit(1)
    os._exit(0)


def write_side_by_side(
    forked: Callable[[], None], forked_output: Path, here: Callable[[], None]
) -> None:
    """Run ``forked`` (which writes ``forked_output``) in a forked process while ``here`` runs."""
    if _cores() < 2 or "fork" not in multiprocessing.get_all_start_methods():
        here()
        forked()
        return
    proc = multiprocessing.get_context("fork").Process(target=_child, args=(forked,), daemon=True)
    proc.start()
    try:
        here()
        proc.join()
    except BaseException:
        with contextlib.suppress(Exception):
            proc.terminate()
        proc.join(TERMINATE_TIMEOUT)
        if proc.is_alive():
            with contextlib.suppress(Exception):
                proc.kill()
            proc.join(TERMINATE_TIMEOUT)
        remove_stale_temps(forked_output.parent)
        raise
    if proc.exitcode == 0:
        record_committed([Committed(forked_output, False)])
    else:
        forked()  # its error, if any, raised here
