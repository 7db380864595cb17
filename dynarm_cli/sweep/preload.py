"""Imported once by the local pool's forkserver (:data:`~dynarm_cli.sweep.engines.PRELOAD_MODULES`):
loads the compiled kernels and lazy imports of a first point (:func:`~dynarm_cli.pipeline.warmup.warm_up`),
so every worker forked from it starts warm instead of loading them in its first point.

The forkserver then exits at once when the sweep's process is gone (``os._exit`` as its first exit
handler): tearing down the loaded libraries (numba's LLVM, Pinocchio, DART) would otherwise keep
it alive for a second after an interrupted sweep. Its workers never run exit handlers (the
forkserver ends them with ``os._exit``), so this concerns the forkserver alone.
"""

from __future__ import annotations

import atexit
import os

from dynarm_cli.pipeline.warmup import warm_up


def _exit_now() -> None:
    os._exit(0)


WARMED = warm_up()
atexit.register(_exit_now)  # registered last: runs first
