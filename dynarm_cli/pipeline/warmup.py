"""Load what a process's first plan or simulation would load, before it is needed.

The first plan of a process loads ~10 compiled (numba) kernels from their cache and imports the
libraries they call lazily (~1 s together); the first log written or read loads rosbags' type
store (~0.2 s). A process that forks workers (the sweep's forkserver, ``dynarm run``) calls
:func:`warm_up` once, so every worker it forks starts with them loaded instead of paying for
them in its first point. Nothing is kept but the loaded code: no result is cached.

The warm-up plans the shipped Fig. 5 task (dynarm3, ~0.1 s) and simulates its first steps into
sinks that keep nothing; kernels whose signature depends on the robot's rotor count load again for
other robots, on first use, as before.
"""

from __future__ import annotations

import contextlib
import warnings

#: Steps of the warm-up simulation (stopped there by its sink).
WARMUP_STEPS = 20


class _EnoughStepsError(Exception):
    """Stops the warm-up simulation."""


def warm_up() -> bool:
    """Run the warm-up; True when it ran, False when it failed (it never raises: a broken
    warm-up only means the first point loads the kernels itself)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            _run()
    except Exception:
        return False
    return True


def _run() -> None:
    from dynarm_cli.log.mcap_decode import typestore
    from dynarm_cli.log.mcap_writer import MESSAGE_TYPES, ros2_msgdef
    from dynarm_cli.pipeline.plan import run_plan
    from dynarm_cli.pipeline.simulate import run_simulation
    from dynarm_cli.resources import scenarios_dir
    from dynarm_cli.scenario import load_scenario

    s = load_scenario(scenarios_dir() / "fig5_case_C.yaml")
    run_plan(s, _discard)
    steps = 0

    def stop_soon(_record: object) -> None:
        nonlocal steps
        steps += 1
        if steps >= WARMUP_STEPS:
            raise _EnoughStepsError

    with contextlib.suppress(_EnoughStepsError):
        run_simulation(s, stop_soon)
    typestore()
    for msgtype in MESSAGE_TYPES:
        ros2_msgdef(msgtype)


def _discard(_record: object) -> None:
    """A sink that keeps nothing."""
