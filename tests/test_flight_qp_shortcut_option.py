"""The scenario key ``flight.qp_shortcut`` (docs/flight.md, docs/model.md "Unconstrained shortcut").

* default (true): a flight ID stage whose optimum under its equality rows lies inside every limit
  returns it without the backend (status ``unconstrained``);
* false: every step goes through the backends; the log's numbers are the same (daqp: bit for bit
  on τ, λ and the state; Clarabel: to its tolerance), only the status (and the solve times) differ,
  and the log's metadata says so;
* a non-boolean value is refused with one line naming the key.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from dynarm_cli.errors import ScenarioError
from dynarm_cli.pipeline.flight_setup import flight_setup
from dynarm_cli.pipeline.flight_sim import run_flight_simulation
from dynarm_cli.scenario import Scenario, load_scenario
from dynarm_cli.scenario.edit import with_edits
from tests.conftest import ROOT

#: A short swing: 0.12 m in 0.3 s, then 0.05 s hold.
SHORT_SWING = {"task.goal": [0.86, 1.10, 1.5], "task.duration": 0.3, "task.hold_after": 0.05}
FIELDS = ("tau", "thrust", "q", "qd", "qdd", "base_pose", "base_twist", "ee_pos", "thrust_vec")


def _swing(**edits: Any) -> Scenario:
    s = load_scenario(ROOT / "scenarios" / "flight_swing.yaml")
    return with_edits(s, {**SHORT_SWING, **edits}, label="")


def _records(s: Scenario) -> list[Any]:
    out: list[Any] = []
    run_flight_simulation(s, out.append)
    return out


@pytest.mark.parametrize(("solver", "atol"), [("daqp", 0.0), ("clarabel", 1e-7)])
def test_backend_every_step_gives_the_same_log(solver: str, atol: float) -> None:
    on = _records(_swing(**{"id.solver": solver}))
    off = _records(_swing(**{"id.solver": solver, "flight.qp_shortcut": False}))
    assert len(on) == len(off) == 351
    statuses_on = {r.status for r in on}
    statuses_off = {r.status for r in off}
    assert "unconstrained" in statuses_on  # the shortcut is taken on the shipped swing
    assert "unconstrained" not in statuses_off  # and never without it
    for a, b in zip(on, off, strict=True):
        for name in FIELDS:
            np.testing.assert_allclose(
                getattr(a, name), getattr(b, name), rtol=0.0, atol=atol, err_msg=name
            )


def test_the_log_metadata_names_the_key_only_when_off() -> None:
    assert "flight.qp_shortcut" not in flight_setup(_swing(), "sim").meta.settings
    off = flight_setup(_swing(**{"flight.qp_shortcut": False}), "sim")
    assert off.meta.settings["flight.qp_shortcut"] == "false"


def test_a_non_boolean_value_is_refused_naming_the_key(tmp_path: Path) -> None:
    text = (ROOT / "scenarios" / "flight_swing.yaml").read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("flight:\n", "flight:\n  qp_shortcut: sometimes\n", 1))
    with pytest.raises(ScenarioError, match=r"flight\.qp_shortcut"):
        load_scenario(bad)
