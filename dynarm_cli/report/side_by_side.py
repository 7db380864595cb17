"""Write two report files at once: one rendered in a forked process, one here (``report.html``
beside ``report.pdf``: the figures are drawn once, then rendered to SVG and to PDF on two cores).

The forked process starts with the drawn figures (fork copies them; nothing is pickled) and
writes the temporary file of its output; this process renames it into place after its own file
(:func:`~dynarm_cli.log.atomic.commit`), so the outputs appear as in a serial run: an interrupt
or an error before the end leaves neither the forked file nor its temporary. When the forked
renderer fails, it runs again here, so its error is raised here as a serial run would raise it.
On one core, or without ``fork``, both run here in turn.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
from collections.abc import Callable
from pathlib import Path

from dynarm_cli.log.atomic import atomic_write, commit, create_temp, discard

#: Bound [s] on the wait for a terminated renderer to exit before it is killed.
TERMINATE_TIMEOUT = 0.5


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _child(render: Callable[[Path], None], target: Path) -> None:
    """Body of the forked renderer: exit status 0 when ``render`` wrote ``target``."""
    try:
        render(target)
    except BaseException:
        os._exit(1)
    os._exit(0)


def write_side_by_side(
    render: Callable[[Path], None], output: Path, here: Callable[[], None]
) -> None:
    """Run ``here`` while a forked process renders ``output`` (``render(path)`` writes the file
    at ``path``); ``output`` is committed after ``here`` returned."""
    if _cores() < 2 or "fork" not in multiprocessing.get_all_start_methods():
        here()
        with atomic_write(output) as tmp:
            render(tmp)
        return
    tmp = create_temp(output)
    proc = multiprocessing.get_context("fork").Process(target=_child, args=(render, tmp))
    try:
        proc.start()
        here()
        proc.join()
    except BaseException:
        if proc.pid is not None:
            with contextlib.suppress(Exception):
                proc.terminate()
            proc.join(TERMINATE_TIMEOUT)
            if proc.is_alive():
                with contextlib.suppress(Exception):
                    proc.kill()
                proc.join(TERMINATE_TIMEOUT)
        discard(tmp)
        raise
    if proc.exitcode != 0:
        discard(tmp)
        with atomic_write(output) as again:
            render(again)  # its error, if any, raised here
        return
    commit(tmp, output)
