"""The flight closed loop's speed-ups keep its numbers (issue 15, "Speed").

* the joint references planned ahead give the same log as the planner stepped in every cycle;
* the compiled gimbal steering, attitude/limit bookkeeping and DART state read equal their numpy /
  Pinocchio references;
* the applied stage through daqp equals the same QP through Clarabel;
* the flight channels, encoded once per step, read back as the records' values.
"""

from __future__ import annotations

import dataclasses
import signal
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from dynarm_cli.control.flight_controller import (
    APPLIED_SOLVER,
    FlightController,
    FlightControllerSettings,
)
from dynarm_cli.control.flight_polytope import gimbal_angles, perpendicular_basis
from dynarm_cli.control.flight_qp import FlightID
from dynarm_cli.control.flight_steering import steer_gimbals
from dynarm_cli.control.flight_types import FlightTargets
from dynarm_cli.log import read_log
from dynarm_cli.log.flight_channels import FlightLogWriter, FlightStepRecord, read_flight_series
from dynarm_cli.pipeline.flight_loop_kernels import (
    base_error,
    cycle_errors,
    state_is_finite,
)
from dynarm_cli.pipeline.flight_setup import JointReferencePlan, flight_setup
from dynarm_cli.pipeline.flight_sim import prepare_flight_simulation, run_flight_simulation
from dynarm_cli.scenario import Scenario, load_scenario
from dynarm_cli.scenario.edit import with_edits
from dynarm_cli.sim.dart_flyer import DartFlyer, dart_to_pinocchio_base
from tests.conftest import ROOT

SCENARIOS = ROOT / "scenarios"
#: A short swing: 0.12 m in 0.3 s, then 0.05 s hold (the references move every cycle).
SHORT_SWING = {
    "task.goal": [0.86, 1.10, 1.5],
    "task.duration": 0.3,
    "task.hold_after": 0.05,
}


def _swing(**edits: Any) -> Scenario:
    s = load_scenario(SCENARIOS / "flight_swing.yaml")
    return with_edits(s, {**SHORT_SWING, **edits}, label="")


def _records(s: Scenario, plan_ahead: bool) -> list[FlightStepRecord]:
    out: list[Any] = []
    run_flight_simulation(s, out.append, plan_ahead=plan_ahead)
    return out


@pytest.mark.parametrize(
    "edits",
    [
        {},
        {"flight.controller": "multirotor"},
        {"id.solver": "daqp", "sim.sensor_noise.q": 1e-3, "sim.rotor_time_constant": 0.02},
    ],
    ids=["whole_body", "multirotor", "daqp_noise_lag"],
)
def test_plan_ahead_log_equals_the_online_planner(edits: dict[str, Any]) -> None:
    s = _swing(**edits)
    ahead, online = _records(s, True), _records(s, False)
    assert len(ahead) == len(online) == 351
    moved = np.ptp([r.q_des for r in ahead], axis=0).max()
    assert moved > 0.01  # the references do change during the run
    for a, b in zip(ahead, online, strict=True):
        assert a.t == b.t and a.status == b.status and a.active_limits == b.active_limits
        for name, value in vars(a).items():
            if isinstance(value, np.ndarray):
                np.testing.assert_allclose(value, getattr(b, name), rtol=0, atol=1e-9, err_msg=name)


def test_plan_ahead_time_is_reported_apart() -> None:
    out = run_flight_simulation(_swing(), lambda _r: None)
    assert out.plan_time > 0.0
    assert out.real_time_factor_with_plan < out.real_time_factor
    expected = out.sim_time / (out.wall_time + out.plan_time)
    assert out.real_time_factor_with_plan == pytest.approx(expected)


def test_joint_reference_plan_refuses_cycles_out_of_order() -> None:
    s = _swing()
    setup = flight_setup(s, "sim")
    pos, vel, acc = setup.trajectory.sample_many(setup.times)
    plan = JointReferencePlan(
        setup.planner, setup.base_position, pos, vel, acc, setup.times, block_size=100
    )
    plan.at(0)
    plan.at(99)
    plan.at(100)  # the next block
    with pytest.raises(ValueError, match=r"cycle 5 asked out of order \(next: 200\)"):
        plan.at(5)


def test_steer_gimbals_equals_the_numpy_reference() -> None:
    rng = np.random.default_rng(3)
    nr = 40
    nominal = rng.normal(size=(nr, 3))
    roll = rng.normal(size=(nr, 3))
    roll[0] = nominal[0]  # a hint along the axis: the fallback e1
    thrust = rng.normal(size=(nr, 3)) * 10.0
    thrust[1] *= 0.01  # below min_thrust: keeps its command
    dofs = rng.integers(0, 3, nr).astype(np.int64)
    dofs[:2] = 2
    total = int(dofs.sum())
    lower = np.full(total, -0.7)
    upper = np.full(total, 0.9)  # some angles clip
    previous = rng.uniform(-0.5, 0.5, total)
    command = previous.copy()
    steer_gimbals(nominal, roll, thrust, dofs, lower, upper, 0.5, command)
    expected, k = previous.copy(), 0
    for i in range(nr):
        d = int(dofs[i])
        if d and np.linalg.norm(thrust[i]) >= 0.5:
            basis = perpendicular_basis(nominal[i], roll[i])
            angles = gimbal_angles(basis.T @ thrust[i], d)
            expected[k : k + d] = np.clip(angles, lower[k : k + d], upper[k : k + d])
        k += d
    np.testing.assert_allclose(command, expected, rtol=0, atol=1e-12)
    assert np.any(command == upper) and np.any(command == lower)
    first_kept = int(dofs[0])
    np.testing.assert_array_equal(command[first_kept : first_kept + 2], previous[2:4])


def test_cycle_errors_equal_the_numpy_reference() -> None:
    rng = np.random.default_rng(5)
    worst = np.zeros(8)
    expected = np.zeros(8)
    sk = np.array([2, 3, 6], dtype=np.int64)
    tau_peak = np.array([30.0, 20.0, 10.0])
    thrust_max = np.full(4, 30.0)
    target = np.array([0.0, 0.0, 1.5])
    for _ in range(20):
        q_true = np.concatenate(
            [
                target + rng.normal(0, 0.01, 3),
                pin.Quaternion(pin.exp3(rng.normal(0, 1, 3))).coeffs(),
                rng.normal(size=8),
            ]
        )
        q_meas = q_true + rng.normal(0, 1e-3, q_true.size)
        ee_t, ee_m, ee_ref = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
        lam, tau = rng.uniform(0, 30, 4), rng.normal(0, 10, 8)
        cycle_errors(
            q_true, q_meas, target, ee_t, ee_m, ee_ref, lam, thrust_max, tau, sk, tau_peak, worst
        )
        R_t = pin.Quaternion(q_true[3:7] / np.linalg.norm(q_true[3:7])).toRotationMatrix()
        R_m = pin.Quaternion(q_meas[3:7] / np.linalg.norm(q_meas[3:7])).toRotationMatrix()
        values = [
            np.linalg.norm(q_true[:3] - target),
            np.linalg.norm(pin.log3(R_t)),
            np.linalg.norm(ee_t - ee_ref),
            np.max(lam / thrust_max),
            np.max(np.abs(tau[sk]) / tau_peak),
            np.linalg.norm(q_meas[:3] - target),
            np.linalg.norm(pin.log3(R_m)),
            np.linalg.norm(ee_m - ee_ref),
        ]
        expected = np.maximum(expected, values)
        np.testing.assert_allclose(worst, expected, rtol=0, atol=1e-12)
        assert base_error(q_true, target) == pytest.approx(values[0], abs=1e-15)


def test_state_is_finite_sees_every_entry() -> None:
    q, v = np.zeros(21), np.zeros(20)
    assert state_is_finite(q, v)
    for arr, idx, bad in ((q, 20, np.nan), (v, 0, np.inf), (v, 19, -np.inf)):
        arr[idx] = bad
        assert not state_is_finite(q, v)
        arr[idx] = 0.0


@pytest.mark.parametrize("angle", [0.0, 3e-5, 0.4, 2.5, np.pi - 1e-6])
def test_dart_flyer_state_equals_the_coordinate_map(angle: float) -> None:
    s = load_scenario(SCENARIOS / "flight_hover.yaml")
    setup = flight_setup(s, "sim")
    flyer = DartFlyer(setup.robot, 1000.0)
    rng = np.random.default_rng(int(angle * 1000))
    axis = rng.normal(size=3)
    R = pin.exp3(angle * axis / np.linalg.norm(axis))
    q = setup.q0.copy()
    q[3:7] = pin.Quaternion(R).coeffs()
    q[7:] += rng.normal(0, 0.1, q.size - 7)
    v = rng.normal(size=setup.model.nv)
    flyer.set_state(q, v)
    q_read, v_read = flyer.state()
    pos = np.asarray(flyer.skeleton.getPositions())
    vel = np.asarray(flyer.skeleton.getVelocities())
    q_ref, v_ref = dart_to_pinocchio_base(pos[:6], vel[:6])
    sign = np.sign(q_read[3:7] @ q_ref[3:7])  # q and −q are the same rotation
    np.testing.assert_allclose(q_read[:3], q_ref[:3], rtol=0, atol=1e-14)
    np.testing.assert_allclose(q_read[3:7], sign * q_ref[3:7], rtol=0, atol=1e-12)
    np.testing.assert_allclose(v_read[:6], v_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(q_read[7:], q[7:], rtol=0, atol=1e-12)
    np.testing.assert_allclose(v_read[6:], v[6:], rtol=0, atol=1e-12)
    assert q_read[6] >= 0.0
    np.testing.assert_allclose(q_read[3:7], sign * q[3:7], rtol=0, atol=1e-9)


def test_applied_stage_through_daqp_equals_clarabel() -> None:
    s = load_scenario(SCENARIOS / "flight_swing.yaml")
    setup = flight_setup(s, "sim")
    fm = setup.model
    settings = FlightControllerSettings(
        base_gains=setup.base_gains, form=setup.form, solver=setup.solver
    )
    ctrl = FlightController(
        fm, setup.weights, setup.limits, setup.q0[7:], setup.base_target, settings
    )
    assert ctrl.direction_id.solver == "clarabel" and ctrl.applied_id.solver == APPLIED_SOLVER
    reference = FlightID(
        fm,
        ctrl.applied_id.weights,
        setup.limits,
        "axis",
        "polyhedral",
        "clarabel",
        hard_tasks=("joints",),
    )
    rng = np.random.default_rng(11)
    for _ in range(10):
        q = setup.q0.copy()
        q[7:] += rng.normal(0, 0.1, q.size - 7)
        v = rng.normal(0, 0.2, fm.nv)
        terms = fm.compute(q, v)
        targets = FlightTargets(base=rng.normal(0, 2, 6), joints=rng.normal(0, 5, fm.n_joints))
        fast = ctrl.applied_id.solve(terms, targets)
        slow = reference.solve(terms, targets)
        np.testing.assert_allclose(fast.thrust, slow.thrust, rtol=0, atol=1e-7)
        np.testing.assert_allclose(fast.tau, slow.tau, rtol=0, atol=1e-7)
        assert fast.residual < 1e-9


def test_flight_channels_read_back_the_records(tmp_path: Path) -> None:
    hover = load_scenario(SCENARIOS / "flight_hover.yaml")
    s = with_edits(
        hover, {"task.hold_after": 0.0, "sim.sensor_noise.base_position": 1e-3}, label=""
    )
    meta = prepare_flight_simulation(s)
    recs: list[Any] = []
    run_flight_simulation(s, recs.append)
    path = tmp_path / "sim.mcap"
    with FlightLogWriter(path, meta, sim=True) as writer:
        for rec in recs:
            writer.write_step(rec)
    series = read_flight_series(path, meta.rotor_names)
    for name in (
        "base_pose",
        "base_pose_target",
        "base_pose_meas",
        "base_twist",
        "base_twist_meas",
    ):
        np.testing.assert_array_equal(series[name], np.array([getattr(r, name) for r in recs]))
    np.testing.assert_array_equal(series["thrust_vec"], np.array([r.thrust_vec for r in recs]))


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs /proc")
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_flight_simulate_interrupted_while_writing_keeps_a_partial_log(
    sig: signal.Signals, tmp_path: Path
) -> None:
    from tests.test_signals import (
        STOP,
        check_partial,
        files_in,
        interrupt,
        one_line,
        start,
        temp_file,
        wait_until,
    )

    text = (SCENARIOS / "flight_hover.yaml").read_text(encoding="utf-8")
    assert "hold_after: 9.9" in text
    long = tmp_path / "long_hover.yaml"  # 60 s: never finishes in a test
    long.write_text(text.replace("hold_after: 9.9", "hold_after: 59.9"), encoding="utf-8")
    out = tmp_path / "out"
    proc = start(["simulate", str(long), "-o", str(out)], tmp_path)
    wait_until(proc, temp_file(out, "sim.mcap", 50_000), "a growing sim.mcap temporary file")
    code, err, stop = interrupt(proc, sig)
    assert code == 128 + sig and stop < STOP
    line = one_line(err)
    assert line.startswith(f"dynarm: interrupted ({sig.name}) at t = ")
    assert files_in(out) == ["sim.partial.mcap"]
    check_partial(out / "sim.partial.mcap", line)


@pytest.fixture(scope="module")
def swing_records() -> list[Any]:
    """The short swing's records, with the diagnostic fields varied step by step."""
    recs: list[Any] = []
    run_flight_simulation(_swing(), recs.append)
    statuses = ("optimal", "unverified", "optimal", "optimal")
    limits = ((), ("thrust.thrust2:max",), (), ("tau.joint2_yaw:min", "thrust.thrust1:min"))
    for k, rec in enumerate(recs):
        rec.status, rec.active_limits = statuses[k % 4], limits[k % 3]
        rec.flagged = k % 5 == 0
    return recs


def _write(path: Path, recs: list[Any], meta: Any, template: bool, chunk: int) -> FlightLogWriter:
    writer = FlightLogWriter(path, meta, sim=True, chunk_size=chunk)
    writer.use_template = template
    with writer:
        for rec in recs:
            writer.write_step(rec)
    return writer


@pytest.mark.parametrize("chunk", [1024 * 1024, 20_000], ids=["1MiB", "20kB"])
def test_templated_flight_log_is_byte_for_byte_the_encoders_log(
    swing_records: list[Any], chunk: int, tmp_path: Path
) -> None:
    meta = prepare_flight_simulation(_swing())
    plain = _write(tmp_path / "plain.mcap", swing_records, meta, False, chunk)
    fast = _write(tmp_path / "fast.mcap", swing_records, meta, True, chunk)
    assert plain._template is None and fast._template is not None
    assert len(fast._template.dynamic_channels) == 1  # the diagnostic status only
    data = (tmp_path / "fast.mcap").read_bytes()
    assert data == (tmp_path / "plain.mcap").read_bytes()
    log = read_log(tmp_path / "fast.mcap")
    assert log.complete and log.n_steps == len(swing_records)
    assert [str(s) for s in log.status] == [r.status for r in swing_records]


def test_step_template_keeps_a_changing_layout_dynamic(swing_records: list[Any]) -> None:
    from dynarm_cli.log.step_template import StepTemplate

    rec = swing_records[1]

    def fixed(stamp: bytes, r: Any) -> bytes:
        return b"\x00\x01" + stamp + r.q.tobytes()

    def by_status(stamp: bytes, r: Any) -> bytes:  # same length, bytes follow a non-float field
        return stamp + (b"A" if r.flagged else b"B") + r.tau.tobytes()

    def by_value(stamp: bytes, r: Any) -> bytes:  # the length follows a value
        return stamp + b"x" * (1 + int(abs(r.t) * 1000) % 3)

    template = StepTemplate.build([(1, fixed), (2, by_status), (3, by_value)], rec)
    assert template is not None and template.dynamic_channels == [2, 3]
    assert StepTemplate.build([(2, by_status)], rec) is None


def test_templated_log_refuses_a_record_of_another_size(
    swing_records: list[Any], tmp_path: Path
) -> None:
    meta = prepare_flight_simulation(_swing())
    bad = dataclasses.replace(swing_records[2], thrust_vec=np.zeros((5, 3)))
    with FlightLogWriter(tmp_path / "sim.mcap", meta, sim=True, keep_partial=True) as writer:
        writer.write_step(swing_records[0])
        writer.write_step(swing_records[1])
        with pytest.raises(ValueError, match=r"t=0\.002: its float fields hold \d+ values, the "):
            writer.write_step(bad)
        writer.write_step(swing_records[2])
    assert read_log(tmp_path / "sim.mcap").n_steps == 3


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"tau": np.zeros(3)}, r"StepRecord\.tau at t=0\.002 has shape \(3,\), expected \(\d+,\)"),
        ({"q_meas": None}, r"StepRecord at t=0\.002 sets optional fields .*, the log started"),
        ({"qd": None}, r"StepRecord\.qd is None"),
    ],
    ids=["shape", "optional_dropped", "none"],
)
def test_templated_log_checks_every_vector_field(
    swing_records: list[Any], tmp_path: Path, change: dict[str, Any], message: str
) -> None:
    meta = prepare_flight_simulation(_swing())
    bad = dataclasses.replace(swing_records[2], **change)
    with FlightLogWriter(tmp_path / "sim.mcap", meta, sim=True, keep_partial=True) as writer:
        writer.write_step(swing_records[0])
        writer.write_step(swing_records[1])  # from here on, the template
        with pytest.raises(ValueError, match=message):
            writer.write_step(bad)
        # the same values as a list of floats: the same shape, accepted
        writer.write_step(dataclasses.replace(swing_records[2], tau=list(swing_records[2].tau)))
    assert read_log(tmp_path / "sim.mcap").n_steps == 3
