"""``dynarm tune``: the power model, the weight search (per joint / per rotor), outputs, CLI."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from dynarm_cli.cli.main import main
from dynarm_cli.model.robot_spec import load_robot_spec
from dynarm_cli.scenario import Scenario, load_scenario, parse_scenario
from dynarm_cli.sweep.errors import TuneError
from dynarm_cli.sweep.tune import (
    PowerModel,
    TuneSettings,
    energy_of_run,
    parse_objective,
    run_in_memory,
    tune,
    tune_settings,
    tuned_scenario,
    weighted_objective,
    write_tune_outputs,
)

ROOT = Path(__file__).resolve().parents[1]
FIG5 = ROOT / "scenarios/fig5_case_C.yaml"
DYNARM3 = ROOT / "robots/dynarm3/robot.yaml"


def _at_rate(rate_hz: float) -> Scenario:
    base = load_scenario(FIG5)
    data = base.spec_dict()
    data["rate_hz"] = rate_hz
    return parse_scenario(data, base.source, base.base_dir)


# --------------------------------------------------------------------------------------------
# power model
# --------------------------------------------------------------------------------------------


def test_power_model_against_a_hand_computation() -> None:
    """dynarm3: 9-inch (0.2286 m) rotors, FoM 0.5, ρ 1.225; joints k_m = 3.651 N·m/√W.

    By hand: A = π 0.2286² / 4 = 0.041043 m², sqrt(2 ρ A) = 0.317106, 38^1.5 = 234.248, so a
    rotor at 38 N draws 234.248 / 0.317106 / 0.5 = 1477.4 W; a joint at 20 N·m draws
    400 / 3.651² = 30.008 W, plus τ q̇ = 2 · 3 = 6 W mechanical (0 when negative)."""
    spec = load_robot_spec(DYNARM3)
    model = PowerModel.from_spec(spec, str(DYNARM3))
    assert model.rotor_names == ("thrust1", "thrust2", "thrust3")
    assert len(model.joint_names) == 6  # the gimbal servos have no motor constant
    thrust = np.array([[38.0, 0.0, -1.0]])
    assert model.rotor_power(thrust)[0] == pytest.approx([1477.4, 0.0, 0.0], rel=1e-4)
    tau = np.array([[20.0, 2.0, 2.0, 0.0, 0.0, 0.0]])
    qd = np.array([[0.0, 3.0, -3.0, 0.0, 0.0, 0.0]])
    copper = model.joint_power(tau)[0]
    assert copper[0] == pytest.approx(30.008, rel=1e-4)
    mech = PowerModel.from_spec(spec, str(DYNARM3), mechanical=True).joint_power(tau, qd)[0]
    assert mech[1] - copper[1] == pytest.approx(6.0) and mech[2] == pytest.approx(copper[2])
    with pytest.raises(TuneError, match="mechanical joint power needs the joint velocity"):
        PowerModel.from_spec(spec, str(DYNARM3), mechanical=True).joint_power(tau)


def test_power_model_needs_the_robot_keys() -> None:
    spec = load_robot_spec(DYNARM3)
    rotors = (spec.rotors[0].model_copy(update={"diameter": None}), *spec.rotors[1:])
    with pytest.raises(TuneError, match=r"robot.yaml: rotors\.thrust1\.diameter: missing"):
        PowerModel.from_spec(spec.model_copy(update={"rotors": rotors}), str(DYNARM3))
    joints = tuple(j.model_copy(update={"motor_constant": None}) for j in spec.skeleton_joints)
    with pytest.raises(TuneError, match="no joint has a motor_constant"):
        PowerModel.from_spec(spec.model_copy(update={"skeleton_joints": joints}), str(DYNARM3))


def test_robot_file_rejects_bad_power_keys(tmp_path: Path) -> None:
    from dynarm_cli.errors import RobotModelError

    text = DYNARM3.read_text().replace("figure_of_merit: 0.5", "figure_of_merit: 1.5", 1)
    bad = tmp_path / "robot.yaml"
    bad.write_text(text)
    with pytest.raises(RobotModelError, match=r"figure_of_merit.*1\.5"):
        load_robot_spec(bad)


def test_energy_of_a_run_is_the_power_summed_over_its_steps() -> None:
    s = _at_rate(50.0)
    run = run_in_memory(s, "plan")
    log = run.log
    assert log is not None
    model = PowerModel.from_spec(load_robot_spec(DYNARM3), "x")
    idx = [log.meta.joint_names.index(n) for n in model.joint_names]
    c_r = np.array(model.rotor_coefficients)
    c_j = np.array(model.joint_coefficients)
    p = (c_r * np.clip(log.thrust, 0, None) ** 1.5).sum(axis=1) + (c_j * log.tau[:, idx] ** 2).sum(
        axis=1
    )
    energy, mean_power = energy_of_run(run, model, "plan")
    assert energy == pytest.approx(float(p.sum()) / 50.0, rel=1e-12)
    assert mean_power == pytest.approx(float(p.mean()), rel=1e-12)
    # a simulation's energy is that of the applied thrust and torque, a plan's the ID's
    from dynarm_cli.runs.sources.dynarm import dataset_from_log

    sim = dataset_from_log(
        dataclasses.replace(log, tau_applied=2.0 * log.tau, thrust_applied=0.5 * log.thrust)
    )
    p_sim = (c_r * np.clip(0.5 * log.thrust, 0, None) ** 1.5).sum(axis=1) + (
        c_j * (2.0 * log.tau[:, idx]) ** 2
    ).sum(axis=1)
    assert energy_of_run(sim, model, "simulate")[0] == pytest.approx(float(p_sim.sum()) / 50.0)
    assert energy_of_run(sim, model, "plan")[0] == pytest.approx(energy)


# --------------------------------------------------------------------------------------------
# settings
# --------------------------------------------------------------------------------------------


def test_objective_parsing_and_the_weighted_mix() -> None:
    assert parse_objective("energy") == {"energy": 1.0}
    assert parse_objective("energy=1, peak_torque=0.5") == {"energy": 1.0, "peak_torque": 0.5}
    terms = {"energy": 100.0, "peak_torque": 0.8, "thrust_margin": 0.25, "tracking_error": None}
    assert weighted_objective(terms, {"energy": 1.0, "thrust_margin": 40.0}) == 90.0
    assert weighted_objective(terms, {"tracking_error": 1.0}) is None
    with pytest.raises(TuneError, match=r"--objective: 'energy=x': weight is not a number"):
        parse_objective("energy=x")
    with pytest.raises(TuneError, match="--objective: empty"):
        parse_objective(" , ")


@pytest.mark.parametrize(
    ("data", "match"),
    [
        (
            {"objective": {"speed": 1.0}},
            r"dynarm tune: objective.speed: invalid value 'speed' \(allowed: energy, peak_torque",
        ),
        ({"objective": {"energy": -1.0}}, r"objective: .*weight of energy must be .*> 0"),
        ({"method": "bfgs"}, r"method: invalid value 'bfgs' \(allowed: powell, nelder-mead"),
        ({"bounds": (1.0, 0.1)}, r"bounds: must satisfy 0 < low < high, got 1.0, 0.1"),
        ({"tune_torque": False, "tune_thrust": False}, "nothing to tune"),
        ({"max_evaluations": 0}, "max_evaluations: must be >= 1, got 0"),
        ({"sped": 1}, r"sped: unknown key \(allowed: objective, mode"),
    ],
)
def test_bad_settings_are_one_line(data: dict[object, object], match: str) -> None:
    with pytest.raises(TuneError, match=match) as info:
        tune_settings(data)
    assert "\n" not in str(info.value)


# --------------------------------------------------------------------------------------------
# search
# --------------------------------------------------------------------------------------------

#: The synthetic run of the known-optimum test: rotor i carries L / w_i [N], the i-th of three
#: skeleton joints T · w_i [N·m], every other joint nothing.
_L, _T = 10.0, 5.0


def _synthetic_runner(base_log: object) -> object:
    from dynarm_cli.pipeline.build import id_weights, load_robot
    from dynarm_cli.runs.sources.dynarm import dataset_from_log

    def run(s: Scenario, mode: str) -> object:
        w2 = id_weights(s, load_robot(s)).thrust
        log = base_log
        n = log.t.size  # type: ignore[attr-defined]
        thrust = np.tile(_L / w2, (n, 1))
        tau = np.zeros_like(log.tau)  # type: ignore[attr-defined]
        names = log.meta.joint_names  # type: ignore[attr-defined]
        tau[:, [names.index(n) for n in ("joint1_yaw", "joint1_pitch", "joint2_yaw")]] = _T * w2
        return dataset_from_log(dataclasses.replace(log, thrust=thrust, tau=tau))  # type: ignore[type-var]

    return run


def test_search_finds_the_analytic_energy_optimum() -> None:
    """With λ_i = L / w_i and τ_i = T w_i the energy per rotor is ∝ c_r (L/w)^1.5 + c_j (T w)²,
    minimal at w* = (0.75 c_r L^1.5 / (c_j T²))^(1/3.5) (about 3.49 for dynarm3's constants);
    Powell on log10 W2 finds it for each rotor, and beats every Table III case."""
    s = _at_rate(20.0)
    base = run_in_memory(s, "plan").log
    model = PowerModel.from_spec(load_robot_spec(DYNARM3), "x")
    c_r, c_j = model.rotor_coefficients[0], model.joint_coefficients[0]
    w_star = (0.75 * c_r * _L**1.5 / (c_j * _T**2)) ** (1 / 3.5)
    assert 3.0 < w_star < 4.0
    settings = TuneSettings(tune_torque=False, bounds=(1e-2, 1e2), max_evaluations=300)
    result = tune(s, settings, runner=_synthetic_runner(base))  # type: ignore[arg-type]
    assert result.best is not None
    assert list(result.best.thrust.values()) == pytest.approx([w_star] * 3, rel=0.03)
    assert result.tuned_joints == ()
    for case, e in result.table_iii().items():
        assert e.objective is not None and result.value is not None
        assert result.value < e.objective, case


def test_same_seed_same_history() -> None:
    s = _at_rate(20.0)
    runner = _synthetic_runner(run_in_memory(s, "plan").log)
    settings = TuneSettings(
        method="differential_evolution", seed=7, tune_torque=False, max_evaluations=40
    )
    a = tune(s, settings, runner=runner)  # type: ignore[arg-type]
    b = tune(s, settings, runner=runner)  # type: ignore[arg-type]
    c = tune(s, settings.model_copy(update={"seed": 8}), runner=runner)  # type: ignore[arg-type]
    assert [dataclasses.asdict(e) for e in a.evaluations] == [
        dataclasses.asdict(e) for e in b.evaluations
    ]
    assert len(a.evaluations) == 40 and "max_evaluations (40) reached" in a.optimizer_message
    assert [e.thrust for e in a.evaluations] != [e.thrust for e in c.evaluations]


def test_tune_on_the_fig5_task_beats_table_iii(tmp_path: Path) -> None:
    """The real planner at 50 Hz: the tuned energy is at most every feasible Table III case's
    and the start's; the history, JSON and tuned scenario are written atomically."""
    s = _at_rate(50.0)
    result = tune(s, TuneSettings(max_evaluations=30))
    assert result.best is not None and result.value is not None
    stages = [e.stage for e in result.evaluations]
    assert stages[:5] == [f"table_iii:{c}" for c in "ABCD"] + ["search"] or stages[:4] == [
        f"table_iii:{c}" for c in "ABCD"
    ]
    cases = result.table_iii()
    assert not cases["D"].feasible  # rotor 2 saturates (paper Sec. V-B)
    assert any("thrust2" in v for v in cases["D"].violations)
    for e in (*cases.values(), *[e for e in result.evaluations if e.stage == "start"]):
        if e.feasible:
            assert e.objective is not None and result.value <= e.objective
    assert set(result.best.torque) >= set(result.tuned_joints) and len(result.best.thrust) == 3
    paths = write_tune_outputs(result, s, tmp_path)
    saved = json.loads(paths["json"].read_text())
    assert saved["value"] == result.value and saved["evaluations"] == len(result.evaluations)
    history = json.loads(paths["history"].read_text())
    assert len(history) == len(result.evaluations)
    header = paths["csv"].read_text().splitlines()[0].split(",")
    assert {"index", "stage", "feasible", "objective", "energy", "W2.thrust1"} <= set(header)
    tuned = tuned_scenario(s, result)
    w1, w2 = tuned.weights_resolved()
    assert isinstance(w2, dict) and w2 == pytest.approx(result.best.thrust)
    assert isinstance(w1, dict) and math.isclose(w1["joint1_yaw"], result.best.torque["joint1_yaw"])
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in paths.values())


def test_no_feasible_weights(tmp_path: Path) -> None:
    s = _at_rate(20.0)
    result = tune(s, TuneSettings(max_evaluations=2))  # cases A and B only, both feasible
    assert result.best is not None and "max_evaluations (2) reached" in result.optimizer_message
    strict = tune(s, TuneSettings(max_evaluations=4, max_tracking_error=1e-15))
    assert strict.best is None
    with pytest.raises(TuneError, match=r"no feasible weights in \[0.0001, 1000\] after 4 runs"):
        tuned_scenario(s, strict)
    assert "scenario" not in write_tune_outputs(strict, s, tmp_path)


# --------------------------------------------------------------------------------------------
# CLI
# --------------------------------------------------------------------------------------------


def test_tune_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scenario = tmp_path / "task.yaml"
    scenario.write_text(FIG5.read_text().replace("rate_hz: 1000", "rate_hz: 50"))
    out = tmp_path / "out"
    code = main(
        [
            "tune",
            str(scenario),
            "--objective",
            "energy=1,peak_torque=100",
            "--max-evaluations",
            "8",
            "-o",
            str(out),
        ]
    )
    text = capsys.readouterr().out
    assert code == 0, text
    assert "tuned W1: joint1_yaw " in text and "tuned W2: thrust1 " in text
    assert "case D" in text and "tuned" in text
    assert (out / "tuned.yaml").is_file() and (out / "tune_history.csv").is_file()
    code = main(["tune", str(scenario), "--method", "bfgs", "-o", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "dynarm tune: method: invalid value 'bfgs' (allowed: powell" in err
    assert not (tmp_path / "x").exists()


def test_tpe_is_seeded_and_needs_optuna(monkeypatch: pytest.MonkeyPatch) -> None:
    """optuna's TPE (the noisy-objective option): the same seed gives the same history; without
    optuna one line says how to install it."""
    s = _at_rate(20.0)
    settings = TuneSettings(method="tpe", seed=3, tune_torque=False, max_evaluations=15)
    monkeypatch.setitem(__import__("sys").modules, "optuna", None)
    with pytest.raises(TuneError, match=r"optuna not installed .*pip install 'dynarm\[tune\]'"):
        tune(s, settings)
    monkeypatch.undo()
    pytest.importorskip("optuna")
    runner = _synthetic_runner(run_in_memory(s, "plan").log)
    a = tune(s, settings, runner=runner)  # type: ignore[arg-type]
    b = tune(s, settings, runner=runner)  # type: ignore[arg-type]
    assert [e.thrust for e in a.evaluations] == [e.thrust for e in b.evaluations]
    assert len(a.evaluations) == 15 and a.best is not None
    assert a.best.objective is not None
    assert all(a.best.objective <= e.objective for e in a.table_iii().values() if e.feasible)  # type: ignore[operator]
