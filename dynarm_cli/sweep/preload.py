"""Imported once by the local pool's forkserver (:data:`~dynarm_cli.sweep.engines.PRELOAD_MODULES`):
loads the compiled kernels and lazy imports of a first point (:func:`~dynarm_cli.pipeline.warmup.warm_up`),
so every worker forked from it starts warm instead of loading them in its first point."""

from __future__ import annotations

from dynarm_cli.pipeline.warmup import warm_up

WARMED = warm_up()
