"""End-to-end planning (paper Sec. V-B): residuals, limits, backend agreement, the Fig. 6 trends."""

from __future__ import annotations

import warnings
from functools import cache
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from dynarm_cli.control.id_qp import TorqueThrustID
from dynarm_cli.control.solvers import installed_solvers
from dynarm_cli.errors import InfeasibleIDError
from dynarm_cli.log.records import StepRecord
from dynarm_cli.model.dynamics import DynamicsTerms, compute_dynamics_terms
from dynarm_cli.pipeline.build import id_limits, id_weights, load_robot
from dynarm_cli.pipeline.plan import run_plan
from dynarm_cli.scenario import Scenario, load_scenario, parse_scenario, scenario_to_yaml
from tests.conftest import ROOT

SCENARIOS = ROOT / "scenarios"


@cache
def _plan(name: str) -> tuple[Scenario, tuple[StepRecord, ...]]:
    s = load_scenario(SCENARIOS / f"{name}.yaml")
    records: list[StepRecord] = []
    run_plan(s, records.append)
    return s, tuple(records)


def _stack(records: tuple[StepRecord, ...], field: str) -> np.ndarray:
    return np.array([getattr(r, field) for r in records])


def _peaks(name: str) -> dict[str, float]:
    s, recs = _plan(name)
    robot = load_robot(s)
    tau, thrust = _stack(recs, "tau"), _stack(recs, "thrust")
    return {
        "thrust": float(thrust.max()),
        "thrust2": float(thrust[:, 1].max()),
        "tau_skeleton": float(np.abs(tau[:, robot.skeleton_idx]).max()),
        "tau_by_thrust": float(np.abs(_stack(recs, "tau_by_thrust")).max()),
        "ee_speed": float(np.linalg.norm(_stack(recs, "ee_vel"), axis=1).max()),
    }


@pytest.mark.parametrize(
    "name",
    [
        "fig5_case_A",
        "fig5_case_B",
        "fig5_case_C",
        "fig5_case_D",
        "fig8_figure_eight",
        "dynarm4x2_swing",
    ],
)
def test_every_step_satisfies_eq4_and_the_limits(name: str) -> None:
    s, recs = _plan(name)
    robot = load_robot(s)
    lim = id_limits(s, robot)
    tau, thrust, rnea = _stack(recs, "tau"), _stack(recs, "thrust"), _stack(recs, "rnea")
    bl = _stack(recs, "tau_by_thrust")
    # ‖M q̈ + C q̇ + g − τ − Σ J_iᵀ[b3; σ_i b3] λ_i‖∞ ≤ 1e-6 at every step
    assert np.abs(rnea - tau - bl).max() <= 1e-6
    assert max(r.residual for r in recs) <= 1e-6
    assert np.all(tau >= lim.tau_min - 1e-6) and np.all(tau <= lim.tau_max + 1e-6)
    assert np.all(thrust >= lim.thrust_min - 1e-6) and np.all(thrust <= lim.thrust_max + 1e-6)
    assert not any(r.flagged for r in recs)
    # the planned end effector follows the reference
    err = np.linalg.norm(_stack(recs, "ee_pos") - _stack(recs, "ee_pos_target"), axis=1)
    assert err.max() <= 1e-6


@pytest.mark.parametrize("name", ["fig5_case_C", "dynarm4x2_swing"])
def test_logged_terms_and_ee_state_are_pinocchios_at_the_logged_state(name: str) -> None:
    """The batched RNEA, per-step B(q) and the IK's end-effector state are what Pinocchio gives
    at each logged (q, q̇, q̈), recomputed one step at a time."""
    s, recs = _plan(name)
    robot = load_robot(s)
    data = robot.model.createData()
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for rec in recs[::50]:
        terms = compute_dynamics_terms(robot, data, rec.q, rec.qd, rec.qdd)
        np.testing.assert_allclose(rec.rnea, terms.rnea, atol=1e-9)
        np.testing.assert_allclose(rec.tau_by_thrust, terms.thrust_map @ rec.thrust, atol=1e-9)
        pin.forwardKinematics(robot.model, data, rec.q, rec.qd)
        ee = pin.updateFramePlacement(robot.model, data, robot.ee_frame_id).translation
        np.testing.assert_allclose(rec.ee_pos, ee, atol=1e-12)
        v = pin.getFrameVelocity(robot.model, data, robot.ee_frame_id, lwa).linear
        np.testing.assert_allclose(rec.ee_vel, v, atol=1e-9)


def test_fig6_trends_across_weight_cases() -> None:
    """A → D: max thrust rises, max joint torque falls; D saturates rotor 2 (paper Sec. V-B-2)."""
    peaks = {c: _peaks(f"fig5_case_{c}") for c in "ABCD"}
    thrusts = [peaks[c]["thrust"] for c in "ABCD"]
    torques = [peaks[c]["tau_skeleton"] for c in "ABCD"]
    assert thrusts == sorted(thrusts) and thrusts[0] < thrusts[-1]
    assert torques == sorted(torques, reverse=True)
    # paper: A ≈ 5 N / 40 N·m; D ≈ 2 N·m with thrust moment > 40 N·m and rotor 2 saturated
    assert peaks["A"]["thrust"] < 10.0 and 35.0 < peaks["A"]["tau_skeleton"] < 50.0
    assert peaks["D"]["tau_skeleton"] < 3.0 and peaks["D"]["tau_by_thrust"] > 40.0
    assert peaks["D"]["thrust2"] == pytest.approx(38.0, abs=1e-6)
    assert peaks["D"]["thrust2"] >= peaks["D"]["thrust"] - 1e-9  # the middle rotor carries most
    # cases A-C: the end-effector side rotor thrusts most
    for c in "ABC":
        _, recs = _plan(f"fig5_case_{c}")
        per_rotor = _stack(recs, "thrust").max(axis=0)
        assert int(np.argmax(per_rotor)) == 2, c
    # peak end-effector speed 1.875 · 1.3 m / 1 s
    assert peaks["C"]["ee_speed"] == pytest.approx(1.875 * 1.3, abs=2e-3)


def test_figure_eight_stays_within_peak_limits() -> None:
    s, recs = _plan("fig8_figure_eight")
    robot = load_robot(s)
    tau = np.abs(_stack(recs, "tau"))
    assert np.all(tau <= robot.torque_peak + 1e-6)
    speed = np.linalg.norm(_stack(recs, "ee_vel"), axis=1)
    assert speed.max() == pytest.approx(2.5, abs=1e-3)


@pytest.mark.parametrize("case", ["C", "D"])
def test_backends_agree_at_every_step(case: str) -> None:
    """Re-solve every planned step with every installed backend, both forms: λ within 1e-4 N."""
    s, recs = _plan(f"fig5_case_{case}")
    robot = load_robot(s)
    w, lim = id_weights(s, robot), id_limits(s, robot)
    ref = _stack(recs, "thrust")
    steps = range(len(recs))  # every planned step
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for solver in installed_solvers():
            for form in ("reduced", "full"):
                ident = TorqueThrustID(
                    robot,
                    w,
                    lim,
                    form,
                    solver,
                    skip_qp_when_inactive=False,
                    direct_api=False,  # type: ignore[arg-type]
                )
                worst = 0.0
                for k in steps:
                    r = recs[k]
                    out = ident.solve(_terms(s, k), r.t)
                    worst = max(worst, float(np.abs(out.thrust - ref[k]).max()))
                    assert out.residual <= 1e-6
                assert worst <= 1e-4, (solver, form, worst)


@cache
def _all_terms(name: str) -> tuple[DynamicsTerms, ...]:
    from dynarm_cli.model.dynamics import compute_dynamics_terms

    s, recs = _plan(name)
    robot = load_robot(s)
    data = robot.model.createData()
    return tuple(compute_dynamics_terms(robot, data, r.q, r.qd, r.qdd) for r in recs)


def _terms(s: Scenario, k: int) -> DynamicsTerms:
    return _all_terms(s.name)[k]


def _variant(base: str, duration: float, **id_changes: object) -> Scenario:
    s = load_scenario(SCENARIOS / f"{base}.yaml")
    data = yaml.safe_load(scenario_to_yaml(s))
    data["task"]["duration"] = duration
    data["id"].update(id_changes)
    return parse_scenario(data, source=f"{base}-variant.yaml", base_dir=SCENARIOS)


def test_infeasible_stop_names_time_and_limits() -> None:
    """The swing-up in 0.4 s needs more than the rated 20 N·m plus full thrust."""
    s = _variant("fig5_case_A", 0.4, torque_limits="rated")
    with pytest.raises(InfeasibleIDError, match=r"t=0\.\d{4} s: .*tau\.joint1_pitch:(min|max)"):
        run_plan(s, lambda r: None)


def test_infeasible_least_violation_flags_steps() -> None:
    s = _variant("fig5_case_A", 0.4, torque_limits="rated", on_infeasible="least_violation")
    recs: list[StepRecord] = []
    run_plan(s, recs.append)
    flagged = [r for r in recs if r.flagged]
    assert flagged and len(flagged) < len(recs)
    assert all(r.status == "least_violation" for r in flagged)
    assert all(any(a.startswith("tau.joint1_pitch") for a in r.active_limits) for r in flagged)
    assert max(r.residual for r in flagged) > 0.5
    tau = _stack(tuple(recs), "tau")
    assert np.abs(tau).max() <= 20.0 + 1e-6


@pytest.mark.parametrize("path", sorted(SCENARIOS.glob("*.yaml")), ids=lambda p: p.stem)
def test_scenario_duration_matches_its_trajectory(path: Path) -> None:
    from dynarm_cli.pipeline.build import build_trajectory

    s = load_scenario(path)
    assert s.duration == pytest.approx(build_trajectory(s).duration + s.task.hold_after, abs=1e-12)
