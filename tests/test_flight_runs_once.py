"""A flight run builds its set-up once and hands back the log it read for its summary
(issue 14: the suite's CPU; `dynarm run` draws the report from that dataset)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dynarm_cli.pipeline import flight_setup as flight_setup_module
from dynarm_cli.scenario import Scenario, load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def _short_hover() -> Scenario:
    s = load_scenario(SCENARIOS / "flight_hover.yaml")
    return s.model_copy(update={"task": s.task.model_copy(update={"hold_after": 0.2})})


@pytest.mark.parametrize("mode", ["plan", "simulate"])
def test_flight_run_builds_its_setup_once_and_returns_its_dataset(
    tmp_path: Path, mode: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    from dynarm_cli.pipeline import flight_plan, flight_sim
    from dynarm_cli.pipeline.runs import plan_to_files, simulate_to_files
    from dynarm_cli.runs.sources.dynarm import load_log

    built: list[str] = []
    real = flight_setup_module.flight_setup

    def counting(s: Scenario, kind: str) -> flight_setup_module.FlightSetup:
        built.append(kind)
        return real(s, kind)

    for module in (flight_setup_module, flight_plan, flight_sim):
        monkeypatch.setattr(module, "flight_setup", counting)
    fn = plan_to_files if mode == "plan" else simulate_to_files
    files = fn(_short_hover(), tmp_path)
    assert built == ["plan" if mode == "plan" else "sim"]
    assert files.dataset is not None
    again = load_log(files.log)
    np.testing.assert_array_equal(files.dataset.log.t, again.log.t)
    np.testing.assert_array_equal(files.dataset.log.tau, again.log.tau)
    assert files.dataset.log.meta.kind == again.log.meta.kind


def test_flight_run_with_a_setup_given_matches_one_built_inside() -> None:
    from dynarm_cli.pipeline.flight_sim import flight_sim_setup, run_flight_simulation

    s = _short_hover()
    inside, given = [], []
    a = run_flight_simulation(s, inside.append)
    b = run_flight_simulation(s, given.append, setup=flight_sim_setup(s))
    assert len(inside) == len(given) > 0
    for ra, rb in zip(inside, given, strict=True):
        np.testing.assert_array_equal(ra.tau, rb.tau)
    assert a.max_base_position_error == b.max_base_position_error
