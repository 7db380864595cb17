"""pipeline/warmup.py: the forkserver's warm-up loads the kernels and never raises."""

from __future__ import annotations

import pytest

from dynarm_cli.pipeline import warmup
from dynarm_cli.sweep.engines import PRELOAD_MODULES


def test_warm_up_loads_the_kernels_of_a_plan_and_a_simulation() -> None:
    from dynarm_cli.control.kernels import unconstrained_optimum
    from dynarm_cli.planning.kernels import dls_step
    from dynarm_cli.planning.loop_kernels import closed_loop_cycle
    from dynarm_cli.planning.target_kernels import plan_targets

    assert warmup.warm_up()
    assert dls_step.overloads and unconstrained_optimum.overloads and closed_loop_cycle.overloads
    assert plan_targets.overloads  # the closed loop's compiled plan ahead


def test_a_failing_warm_up_is_only_reported(monkeypatch: pytest.MonkeyPatch) -> None:
    def broken() -> None:
        raise RuntimeError("no data folder")

    monkeypatch.setattr(warmup, "_run", broken)
    assert warmup.warm_up() is False


def test_the_forkserver_warms_up_last() -> None:
    assert PRELOAD_MODULES[-1] == "dynarm_cli.sweep.preload"
