"""The multi-rate direction stage (``flight.direction_rate_hz``, docs/flight.md).

* unset or equal to ``rate_hz``: every cycle solves it (the same log as before the key);
* slower: the gimbal commands are held between the cycles that solve it, the applied stage runs
  every cycle;
* a rate that is not a divisor of ``rate_hz`` is refused with one line naming the key.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from dynarm_cli.errors import ScenarioError
from dynarm_cli.pipeline.flight_setup import direction_cycles, flight_setup
from dynarm_cli.pipeline.flight_sim import run_flight_simulation
from dynarm_cli.scenario import Scenario, load_scenario
from dynarm_cli.scenario.edit import with_edits
from tests.conftest import ROOT

#: A short swing: 0.12 m in 0.3 s, then 0.05 s hold (the references move every cycle).
SHORT_SWING = {"task.goal": [0.86, 1.10, 1.5], "task.duration": 0.3, "task.hold_after": 0.05}


def _swing(**edits: Any) -> Scenario:
    s = load_scenario(ROOT / "scenarios" / "flight_swing.yaml")
    return with_edits(s, {**SHORT_SWING, **edits}, label="")


def _records(s: Scenario) -> list[Any]:
    out: list[Any] = []
    run_flight_simulation(s, out.append)
    return out


def _gimbal_commands(s: Scenario, records: list[Any]) -> np.ndarray:
    gi = list(flight_setup(s, "sim").robot.vectoring_idx)
    return np.array([r.q_des[gi] for r in records])


def test_direction_rate_at_the_control_rate_is_the_default_log() -> None:
    default = _records(_swing())
    same = _records(_swing(**{"flight.direction_rate_hz": 1000.0}))
    assert len(default) == len(same) == 351
    for a, b in zip(default, same, strict=True):
        assert a.status == b.status and a.active_limits == b.active_limits
        for name, value in vars(a).items():
            if isinstance(value, np.ndarray) and name != "solve_time":
                np.testing.assert_array_equal(value, getattr(b, name), err_msg=name)


def test_slower_direction_stage_holds_the_gimbal_commands_between_its_cycles() -> None:
    s = _swing(**{"flight.direction_rate_hz": 250.0})
    assert direction_cycles(s) == 4
    assert flight_setup(s, "sim").meta.settings["flight.direction_rate_hz"] == "250"
    records = _records(s)
    cmd = _gimbal_commands(s, records)
    steps = np.abs(np.diff(cmd, axis=0)).max(axis=1)  # steps[k]: cycle k → k + 1
    solved = np.arange(1, len(records)) % 4 == 0
    assert np.all(steps[~solved] == 0.0)  # held between the direction cycles
    assert np.count_nonzero(steps[solved] > 1e-6) > 40  # and moving at them
    # the applied stage still runs every cycle: the thrusts change at the held cycles too
    lam = np.array([r.thrust for r in records])
    assert np.abs(np.diff(lam, axis=0)).max(axis=1)[~solved].min() > 0.0
    # the swing still tracks, a little worse (docs/flight.md's table)
    ee_err = max(float(np.linalg.norm(r.ee_pos - r.ee_pos_target)) for r in records)
    ee_err_default = max(
        float(np.linalg.norm(r.ee_pos - r.ee_pos_target)) for r in _records(_swing())
    )
    assert ee_err_default < ee_err < 1.2 * ee_err_default


@pytest.mark.parametrize(
    ("rate", "message"),
    [
        (1500.0, r"flight\.direction_rate_hz: 1500 Hz \(allowed: > 0, <= rate_hz = 1000 Hz"),
        (300.0, r"flight\.direction_rate_hz: 300 Hz \(allowed: .*integer multiple of it\)"),
        (999.0, r"flight\.direction_rate_hz: 999 Hz"),
    ],
)
def test_direction_rate_not_dividing_the_control_rate_is_refused(rate: float, message: str) -> None:
    s = _swing(**{"flight.direction_rate_hz": rate})
    with pytest.raises(ScenarioError, match=message):
        run_flight_simulation(s, lambda _r: None)


@pytest.mark.parametrize("rate", [0.0, -10.0])
def test_direction_rate_not_positive_is_refused_by_the_schema(rate: float) -> None:
    with pytest.raises(ScenarioError, match=r"flight\.direction_rate_hz"):
        _swing(**{"flight.direction_rate_hz": rate})


def test_direction_rate_key_from_a_scenario_file(tmp_path: Path) -> None:
    text = (ROOT / "scenarios" / "flight_swing.yaml").read_text()
    path = tmp_path / "swing.yaml"
    path.write_text(text.replace("flight:\n", "flight:\n  direction_rate_hz: 100\n", 1))
    assert direction_cycles(load_scenario(path)) == 10
