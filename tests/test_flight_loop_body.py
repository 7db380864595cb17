"""The flight loop's own per-cycle work (issue 15, "Speed") keeps the log's numbers bit for bit.

The loop of :func:`run_flight_simulation` computes its derived arrays (applied thrusts, thrust
vectors, joint references with the gimbal commands, M q̈ + h, the worst errors) in one compiled
call and builds its records without the dataclass ``__init__``. Here every record of short hovers
and swings, with the realism options on and off and with the multirotor baseline, is compared bit
for bit with the numpy formulas the loop used before (:class:`RotorThrust`, ``@``, fancy indexing,
:func:`cycle_errors`), evaluated on the cycle's own inputs captured from the controller, the
terms and DART.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest

from dynarm_cli.control.flight_controller import FlightController
from dynarm_cli.errors import SimulationDivergedError
from dynarm_cli.log.flight_channels import FlightStepRecord
from dynarm_cli.pipeline import flight_sim
from dynarm_cli.pipeline.flight_loop_kernels import (
    WORST_SLOTS,
    cycle_errors,
    cycle_outputs,
    loop_constants,
    state_error,
)
from dynarm_cli.pipeline.flight_realism import RotorThrust, lag_factor, measure
from dynarm_cli.pipeline.flight_setup import JointReferencePlan, flight_setup
from dynarm_cli.pipeline.flight_sim import (
    PROGRESS_EVERY,
    MultirotorBaseline,
    fast_record,
    record_fields_match,
    record_is_plain,
    run_flight_simulation,
    slow_record,
)
from dynarm_cli.scenario import Scenario, load_scenario
from dynarm_cli.scenario.edit import with_edits
from dynarm_cli.sim.dart_flyer import DartFlyer
from tests.conftest import ROOT

SCENARIOS = ROOT / "scenarios"
#: A short swing: 0.12 m in 0.3 s, then 0.05 s hold (the references move every cycle).
SHORT_SWING = {"task.goal": [0.86, 1.10, 1.5], "task.duration": 0.3, "task.hold_after": 0.05}
#: Every realism option of a flight simulation.
REALISM = {
    "sim.sensor_noise.q": 1e-3,
    "sim.sensor_noise.qd": 2e-3,
    "sim.sensor_noise.base_position": 1e-3,
    "sim.sensor_noise.base_attitude": 1e-3,
    "sim.sensor_noise.base_velocity": 1e-3,
    "sim.sensor_noise.base_angular_velocity": 1e-3,
    "sim.rotor_time_constant": 0.02,
    "sim.thrust_noise": 0.2,
    "sim.model_mismatch.mass_scale": 1.02,
}


def _hover(**edits: Any) -> Scenario:
    s = load_scenario(SCENARIOS / "flight_hover.yaml")
    return with_edits(s, {"task.hold_after": 0.2, **edits}, label="")


def _swing(**edits: Any) -> Scenario:
    s = load_scenario(SCENARIOS / "flight_swing.yaml")
    return with_edits(s, {**SHORT_SWING, **edits}, label="")


class _Capture:
    """The inputs of every cycle, taken from the parts the loop calls (one run)."""

    def __init__(self, monkeypatch: pytest.MonkeyPatch) -> None:
        self.states: list[tuple[np.ndarray, np.ndarray]] = []
        self.refs: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self.commands: list[Any] = []
        self.baseline: list[tuple[np.ndarray, np.ndarray]] = []

        def wrap(cls: type, name: str, keep: Any) -> None:
            original = getattr(cls, name)

            def wrapper(*args: Any, **kwargs: Any) -> Any:
                out = original(*args, **kwargs)
                keep(args[0], out)
                return out

            monkeypatch.setattr(cls, name, wrapper)

        wrap(DartFlyer, "state", lambda _s, out: self.states.append((out[0].copy(), out[1].copy())))
        wrap(JointReferencePlan, "at", lambda _s, out: self.refs.append(out))
        wrap(FlightController, "step", lambda _s, out: self.commands.append(out))
        wrap(
            MultirotorBaseline,
            "step",
            lambda b, out: self.baseline.append((out[1].copy(), b.gimbal_cmd.copy())),
        )


def _same(a: Any, b: Any) -> bool:
    """Bit for bit: the same dtype, shape and bytes."""
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def _reference_records(
    s: Scenario, cap: _Capture, records: list[FlightStepRecord]
) -> tuple[list[dict[str, Any]], np.ndarray]:
    """Every record's derived fields at the loop's former numpy formulas; the worst errors."""
    setup = flight_setup(s, "sim")
    fm, robot, cfg = setup.model, setup.robot, s.sim
    gi = np.asarray(robot.vectoring_idx, dtype=np.intp)
    sk = np.asarray(robot.skeleton_idx, dtype=np.int64)
    _, tau_peak = robot.torque_limits("peak")
    rng = np.random.default_rng(cfg.seed)
    rotors = RotorThrust(cfg, 1.0 / s.rate_hz, robot.thrust_min, robot.thrust_max, rng)
    whole_body = s.flight.controller == "whole_body"
    commands = cap.commands[1:]  # the first: the gimbal commands before the run
    worst = np.zeros(len(WORST_SLOTS))
    out = []
    for k, rec in enumerate(records):
        q_true, v_true = cap.states[k]
        measured = measure(cfg, rng, q_true, v_true)  # the same draws, in the same order
        q, v, noisy = measured.q, measured.v, measured.noisy
        terms = fm.compute(q, v)
        terms_true = fm.compute(q_true, v_true) if noisy else terms
        q_ref = cap.refs[k][0]
        if whole_body:
            cmd = commands[k]
            lam, tau, gimbal_cmd = cmd.thrust, cmd.tau, cmd.gimbal_command
            rnea = (terms.mass_matrix[6:] @ cmd.applied.qdd) + terms.bias[6:]
        else:
            lam, gimbal_cmd = cap.baseline[k]
            tau = rec.tau
            rnea = terms.bias[6:].copy()
        lam_applied = rotors.apply(lam)
        q_des = q_ref.copy()
        q_des[gi] = gimbal_cmd
        ee_vel = terms_true.ee_jacobian_world @ v_true
        out.append(
            {
                "q": q[7:],
                "qd": v[6:],
                "q_true": q_true[7:],
                "qd_true": v_true[6:],
                "base_pose": q_true[:7],
                "base_pose_meas": q[:7],
                "base_twist": v_true[:6],
                "base_twist_meas": v[:6],
                "q_des": q_des,
                "tau": tau,
                "thrust": lam,
                "thrust_cmd": lam,
                "thrust_applied": lam_applied,
                "thrust_vec": lam_applied[:, None] * terms_true.rotor_axis_world,
                "tau_by_thrust": terms.thrust_map_axis[6:] @ lam,
                "rnea": rnea,
                "ee_pos": terms_true.ee_pos_world,
                "ee_pos_meas": terms.ee_pos_world,
                "ee_vel": ee_vel,
                "ee_vel_meas": terms.ee_jacobian_world @ v if noisy else ee_vel,
            }
        )
        cycle_errors(
            q_true, q, setup.base_position, terms_true.ee_pos_world, terms.ee_pos_world,
            rec.ee_pos_target, lam, robot.thrust_max, tau, sk, tau_peak[sk], worst,
        )  # fmt: skip
    return out, worst


CASES = {
    "hover": _hover(),
    "hover_realism": _hover(**REALISM),
    "swing": _swing(),
    "swing_daqp_realism": _swing(**{"id.solver": "daqp", **REALISM}),
    "swing_lag_only": _swing(**{"sim.rotor_time_constant": 0.05}),
    "multirotor_realism": _swing(**{"flight.controller": "multirotor", **REALISM}),
}


@pytest.mark.parametrize("name", list(CASES))
def test_loop_records_equal_the_numpy_formulas_bit_for_bit(
    name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    s = CASES[name]
    cap = _Capture(monkeypatch)
    records: list[Any] = []
    outcome = run_flight_simulation(s, records.append)
    monkeypatch.undo()
    assert len(records) == len(cap.states) == outcome.steps
    expected, worst = _reference_records(s, cap, records)
    fields = [f.name for f in dataclasses.fields(FlightStepRecord)]
    for rec, ref in zip(records, expected, strict=True):
        assert type(rec) is FlightStepRecord and list(vars(rec)) == fields
        for field, value in ref.items():
            assert _same(getattr(rec, field), value), f"t={rec.t}: {field}"
    if "realism" in name:  # the options act: the measured state and the applied thrust differ
        assert not _same(records[5].q, records[5].q_true)
        assert not _same(records[5].thrust_applied, records[5].thrust)
    if "lag" in name:
        assert np.abs(records[50].thrust_applied - records[50].thrust).max() > 1e-3
    names = [f.name for f in dataclasses.fields(flight_sim.FlightSimOutcome)]
    got = [getattr(outcome, f) for f in names if f.startswith("max_")]
    assert got == [float(x) for x in worst]


def test_cycle_outputs_equal_rotor_thrust_and_numpy_at_random_inputs() -> None:
    rng = np.random.default_rng(21)
    nr, n, sk, gi = 5, 11, np.array([0, 1, 4, 7]), np.array([2, 3, 5, 6, 8, 9, 10])
    lo, hi = np.full(nr, 1.0), rng.uniform(20.0, 40.0, nr)
    tau_peak, base = rng.uniform(5.0, 30.0, sk.size), rng.normal(size=3)
    for alpha in (1.0, 0.3):
        for noisy in (False, True):
            limits, indices, carry = loop_constants(lo, hi, tau_peak, base, alpha, gi, sk)
            ref_rng, draws = np.random.default_rng(7), np.random.default_rng(7)
            cfg = type("Cfg", (), {"rotor_time_constant": 0.0, "thrust_noise": 0.5 * noisy})()
            rotors = RotorThrust(cfg, 1e-3, lo, hi, ref_rng)  # type: ignore[arg-type]
            rotors.alpha = alpha
            worst = np.zeros(len(WORST_SLOTS))
            for _ in range(30):
                lam = rng.uniform(-5.0, 45.0, nr)  # some beyond either limit
                axes = rng.normal(size=(nr, 3))
                q_ref, gimbal = rng.normal(size=n), rng.normal(size=gi.size)
                mq, bias = rng.normal(size=n), rng.normal(size=6 + n)
                q_true, q_meas = rng.normal(size=7 + n), rng.normal(size=7 + n)
                ee_t, ee_m, ee_ref = (rng.normal(size=3) for _ in range(3))
                tau = rng.normal(0.0, 10.0, n)
                noise = draws.normal(0.0, 0.5, (nr,)) if noisy else np.empty(0)
                out, vectors, rnea = np.empty(nr + n), np.empty((nr, 3)), mq.copy()
                cycle_outputs(
                    lam, noise, axes, q_ref, gimbal, rnea, bias, q_true, q_meas, ee_t, ee_m,
                    ee_ref, tau, limits, indices, carry, out, vectors,
                )  # fmt: skip
                applied = rotors.apply(lam)
                q_des = q_ref.copy()
                q_des[gi] = gimbal
                assert _same(out[:nr], applied)
                assert _same(vectors, applied[:, None] * axes)
                assert _same(out[nr:], q_des)
                assert _same(rnea, mq + bias[6:])
                cycle_errors(
                    q_true, q_meas, base, ee_t, ee_m, ee_ref, lam, hi, tau, sk, tau_peak, worst
                )
                assert _same(carry[: len(WORST_SLOTS)], worst)
    kept = rng.normal(size=n)
    rnea = kept.copy()
    cycle_outputs(
        lam, np.empty(0), axes, q_ref, gimbal, rnea, np.empty(0), q_true, q_meas, ee_t, ee_m,
        ee_ref, tau, limits, indices, carry, np.empty(nr + n), np.empty((nr, 3)),
    )  # fmt: skip
    assert _same(rnea, kept)  # no bias: rnea_joints as given (the baseline's h)


def test_state_error_is_the_base_distance_or_minus_one() -> None:
    q, v, target = np.zeros(21), np.zeros(20), np.array([0.3, -0.4, 0.0])
    q[:3] = [0.0, 0.0, 1.2]
    assert state_error(q, v, target) == pytest.approx(np.linalg.norm(q[:3] - target), abs=1e-15)
    for arr, idx, bad in ((q, 20, np.nan), (q, 0, np.inf), (v, 19, -np.inf)):
        saved = arr[idx]
        arr[idx] = bad
        assert state_error(q, v, target) == -1.0
        arr[idx] = saved


def _diverging_state(monkeypatch: pytest.MonkeyPatch, at: int, change: Any) -> None:
    """DART's state read returns ``change(q, v)`` from cycle ``at`` on."""
    original = DartFlyer.state
    count = [0]

    def state(self: DartFlyer) -> tuple[np.ndarray, np.ndarray]:
        q, v = original(self)
        count[0] += 1
        if count[0] > at:
            change(q, v)
        return q, v

    monkeypatch.setattr(DartFlyer, "state", state)


def test_base_far_from_its_target_stops_the_run(monkeypatch: pytest.MonkeyPatch) -> None:
    def lift(q: np.ndarray, _v: np.ndarray) -> None:
        q[2] += 1.5

    _diverging_state(monkeypatch, 5, lift)
    with pytest.raises(
        SimulationDivergedError,
        match=r"^t=0\.0050 s: flight: the base left its target by 1\.5 m \(allowed: 1 m\)$",
    ):
        run_flight_simulation(_swing(), lambda _r: None)


def test_non_finite_state_stops_the_run(monkeypatch: pytest.MonkeyPatch) -> None:
    def spoil(_q: np.ndarray, v: np.ndarray) -> None:
        v[-1] = np.nan

    _diverging_state(monkeypatch, 3, spoil)
    with pytest.raises(SimulationDivergedError, match=r"^t=0\.0030 s: flight: non-finite state$"):
        run_flight_simulation(_swing(), lambda _r: None)


def test_progress_is_reported_every_hundred_cycles_and_at_the_end() -> None:
    calls: list[tuple[int, int]] = []
    out = run_flight_simulation(_swing(), lambda _r: None, lambda k, n: calls.append((k, n)))
    n = out.steps
    assert n == 351 and PROGRESS_EVERY == 100
    assert calls == [(100, n), (200, n), (300, n), (n, n)]


def test_fast_record_is_the_dataclass_init(monkeypatch: pytest.MonkeyPatch) -> None:
    records: list[Any] = []
    run_flight_simulation(_hover(**{"task.hold_after": 0.0}), records.append)
    values = dict(vars(records[-1]))
    assert record_fields_match(values)
    fast, slow = fast_record(dict(values)), slow_record(dict(values))
    assert type(fast) is type(slow) is FlightStepRecord
    assert list(vars(fast)) == list(vars(slow))
    assert all(vars(fast)[k] is vars(slow)[k] for k in values)
    assert record_is_plain()


def test_record_fields_match_only_every_field_in_order() -> None:
    records: list[Any] = []
    run_flight_simulation(_hover(**{"task.hold_after": 0.0}), records.append)
    values = dict(vars(records[0]))
    assert record_fields_match(values)
    missing = dict(values)
    del missing["thrust_vec"]
    unknown = {**values, "thrust_vector": None}
    swapped = dict(values)
    first = next(iter(swapped))
    swapped[first] = swapped.pop(first)  # the same keys, another order
    for bad in (missing, unknown, swapped):
        assert not record_fields_match(bad)


def test_a_record_class_with_other_fields_gets_them_from_its_init(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    @dataclasses.dataclass(kw_only=True)
    class Extended(FlightStepRecord):
        extra: float = 7.0  # a field the loop does not set: its default

    monkeypatch.setattr(flight_sim, "FlightStepRecord", Extended)
    records: list[Any] = []
    run_flight_simulation(_hover(**{"task.hold_after": 0.0}), records.append)
    assert len(records) == 101
    assert all(type(r) is Extended and r.extra == 7.0 for r in records)


@dataclasses.dataclass(kw_only=True)
class _Plain:
    x: float


@dataclasses.dataclass(kw_only=True, frozen=True)
class _Frozen:
    x: float


@dataclasses.dataclass(kw_only=True, slots=True)
class _Slots:
    x: float


@dataclasses.dataclass(kw_only=True)
class _PostInit:
    x: float

    def __post_init__(self) -> None:
        self.x = float(self.x)


@pytest.mark.parametrize(
    ("cls", "plain"),
    [(_Plain, True), (_Frozen, False), (_Slots, False), (_PostInit, False), (int, False)],
)
def test_record_is_plain_only_for_a_plain_dataclass(cls: type, plain: bool) -> None:
    assert record_is_plain(cls) is plain


def test_a_record_class_that_is_not_plain_goes_through_its_init(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(flight_sim, "record_is_plain", lambda cls=None: False)
    built: list[int] = []
    original = flight_sim.slow_record

    def counting(values: dict[str, Any]) -> FlightStepRecord:
        built.append(1)
        return original(values)

    monkeypatch.setattr(flight_sim, "slow_record", counting)
    records: list[Any] = []
    s = _hover(**{"task.hold_after": 0.0})
    run_flight_simulation(s, records.append)
    assert len(built) == len(records) == 101


def test_lag_factor_of_the_loop_is_the_rotor_thrust_one() -> None:
    s = _swing(**{"sim.rotor_time_constant": 0.02})
    rotors = RotorThrust(s.sim, 1e-3, np.zeros(1), np.ones(1), np.random.default_rng(0))
    assert rotors.alpha == lag_factor(0.02, 1e-3) == pytest.approx(1e-3 / 0.021)


def test_gemv_of_takes_np_dot_only_for_c_contiguous_matrices() -> None:
    s = _hover()
    setup = flight_setup(s, "sim")
    terms = setup.model.compute(setup.q0, np.zeros(setup.model.nv))
    assert flight_sim.gemv_of(terms) is np.dot
    fortran = dataclasses.replace(terms, mass_matrix=np.asfortranarray(terms.mass_matrix))
    assert flight_sim.gemv_of(fortran) is np.matmul
    rng = np.random.default_rng(9)
    for _ in range(300):  # what the loop relies on: np.dot is @, bit for bit, for C rows
        for shape in ((20, 20), (20, 4), (3, 20), (26, 26)):
            a, x = rng.normal(size=shape)[6 if shape[0] > 6 else 0 :], rng.normal(size=shape[1])
            assert _same(np.dot(a, x), a @ x)
