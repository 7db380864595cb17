"""`dynarm simulate` with a floating base: DART with a free root, the flight controller or the
multirotor baseline (docs/flight.md).

Every control cycle, at the measured DART state (free-flyer coordinates,
:class:`~dynarm_cli.sim.dart_flyer.DartFlyer`): the joint references of the end-effector target
with the base at its target (:mod:`dynarm_cli.pipeline.flight_setup`), then

* ``flight.controller: whole_body`` — :class:`~dynarm_cli.control.flight_controller.FlightController`:
  desired thrust vectors steer the gimbals; the applied (τ, λ) come from the flight ID at the
  rotors' *actual* axes (gimbal lag handled);
* ``flight.controller: multirotor`` — the baseline the paper's introduction criticises: the body
  frozen in its current shape is a rigid multirotor; the thrust vectors that give the base-pose
  PD's wrench on that rigid body (least squares, magnitude clipped to λ_max) steer the gimbals
  and are applied along the actual axes; the joints are position servos (``sim.joint_pd``; the
  gimbals at the ``sim.gimbal_pd`` gains towards the commanded angles), run inside DART as
  implicit joint springs and dampers (:meth:`~dynarm_cli.sim.dart_flyer.DartFlyer.set_joint_servos`),
  as a servo's own high-rate loop is — an explicit PD at 1 kHz on the base link's small roll
  inertia is unstable by itself, which would say nothing about the method.

One DART step per cycle (``sim.step_hz`` = ``rate_hz``). The realism options (rotor lag, thrust
and sensor noise on the joints and the base, model mismatch; :mod:`~dynarm_cli.pipeline.flight_realism`)
apply as in the fixed-base simulation: the controller sees the measured state, the worst errors
come from the true DART state (the measured ones alongside, ``*_meas``). A base more than 1 m from
its target or a non-finite state raises :class:`SimulationDivergedError`.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dynarm_cli.control.flight_controller import FlightController, FlightControllerSettings
from dynarm_cli.control.flight_steering import GimbalSteering
from dynarm_cli.control.flight_tasks import BaseIntegrator, base_pid_target
from dynarm_cli.errors import ScenarioError, SimulationDivergedError
from dynarm_cli.log.flight_channels import FlightStepRecord
from dynarm_cli.log.records import LogMeta
from dynarm_cli.model.floating import FlightTerms
from dynarm_cli.pipeline.build import per_name_vector
from dynarm_cli.pipeline.flight_loop_kernels import (
    cycle_outputs,
    loop_constants,
    rigid_allocation,
    rigid_bias,
    state_error,
)
from dynarm_cli.pipeline.flight_realism import lag_factor, measure
from dynarm_cli.pipeline.flight_setup import (
    FlightSetup,
    JointReferencePlan,
    direction_cycles,
    flight_setup,
)
from dynarm_cli.pipeline.plan import Progress, StepSink
from dynarm_cli.scenario import Scenario
from dynarm_cli.trajectory import EEReference

FloatArray = NDArray[np.float64]
MAX_BASE_ERROR = 1.0  # [m]
#: Cycles between two calls of the progress callback (and the last cycle): ``dynarm simulate``'s
#: rich progress bar added 6–25 µs to every cycle (its mean update; the median call ~1 µs).
PROGRESS_EVERY = 100


@dataclass(frozen=True)
class FlightSimOutcome:
    """What a flight simulation did (worst errors over the run, of the true DART state; the
    ``*_meas`` twins of the state the controller measured)."""

    meta: LogMeta
    steps: int
    wall_time: float  # [s] controller + engine + log, excluding set-up and the plan ahead
    sim_time: float  # [s]
    max_base_position_error: float  # [m]
    max_base_attitude_error: float  # [rad]
    max_ee_error: float  # [m]
    max_thrust_ratio: float  # max λ / λ_max
    max_torque_ratio: float  # max |τ| / τ_peak over the joints
    max_base_position_error_meas: float  # [m]
    max_base_attitude_error_meas: float  # [rad]
    max_ee_error_meas: float  # [m]
    plan_time: float = 0.0  # [s] the joint references planned ahead of the cycles

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second (the plan ahead not counted)."""
        return self.sim_time / self.wall_time if self.wall_time > 0 else float("inf")

    @property
    def real_time_factor_with_plan(self) -> float:
        """The same, with the time of the references planned ahead counted in."""
        total = self.wall_time + self.plan_time
        return self.sim_time / total if total > 0 else float("inf")


def prepare_flight_simulation(s: Scenario) -> LogMeta:
    """Build and check everything a flight simulation needs; its log metadata."""
    return flight_sim_setup(s).meta


def flight_sim_setup(s: Scenario) -> FlightSetup:
    """Check the simulation keys of ``s`` and build its :class:`FlightSetup` (once per run:
    :func:`run_flight_simulation` takes it)."""
    if s.sim.controller != "integrated":
        raise ScenarioError(
            f"{s.source}: sim.controller: {s.sim.controller!r} is a fixed-base controller "
            "(with base: floating choose flight.controller: whole_body or multirotor; allowed "
            "here: integrated, the default)"
        )
    if abs(s.sim.step_hz - s.rate_hz) > 1e-9 * s.rate_hz:
        raise ScenarioError(
            f"{s.source}: sim.step_hz: {s.sim.step_hz:g} Hz (allowed with base: floating: "
            f"rate_hz, {s.rate_hz:g} Hz — one DART step per control cycle)"
        )
    return flight_setup(s, "sim")


class MultirotorBaseline:
    """Rigid-multirotor thrust allocation from the current shape + separate joint PD."""

    def __init__(
        self,
        setup: FlightSetup,
        kp: FloatArray,
        kd: FloatArray,
        base_integrator: BaseIntegrator | None = None,
    ) -> None:
        self.setup = setup
        self.base_integrator = base_integrator
        self.kp, self.kd = kp, kd
        robot = setup.robot
        self.gimbal_cmd = np.zeros(len(robot.vectoring_idx))
        self._steering = GimbalSteering(setup.model)
        self._gimbal_idx = np.asarray(robot.vectoring_idx, dtype=np.intp)
        self._n_rotors = len(robot.thrust_max)

    def step(
        self,
        q: FloatArray,
        v: FloatArray,
        terms: FlightTerms,
        q_ref: FloatArray,
        qd_ref: FloatArray,
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(joint references with the gimbal commands (n,) [rad], λ along the actual axes (Nr,)
        [N], desired thrust vectors (Nr, 3) [N], world frame)."""
        fm, robot = self.setup.model, self.setup.robot
        pos, R = fm.base_pose(q)
        a = base_pid_target(
            pos, R, v[:6], self.setup.base_target, self.setup.base_gains, self.base_integrator
        )
        # Rigid body of the current shape: M_bb (6×6, base frame) and the gravity on it; the
        # joint motion and its coupling terms are ignored (the conventional assumption). Its
        # bias is the RNEA's base rows at [v_base; 0] (rigid_bias: that RNEA in closed form).
        mass_base = np.ascontiguousarray(terms.mass_matrix[:6, :6])  # the kernel's @: BLAS
        h_rigid = rigid_bias(mass_base, R, v[:6], fm.gravity_world)
        f = np.empty((self._n_rotors, 3))
        lam = np.empty(self._n_rotors)
        rigid_allocation(
            mass_base, a, h_rigid, terms.thrust_map_vector[:6],
            terms.rotor_axis_world, robot.thrust_min, robot.thrust_max, f, lam,
        )  # fmt: skip
        self.gimbal_cmd = self.gimbal_cmd.copy()
        self._steering.update(terms.nominal_axis_world, terms.roll_axis_world, f, self.gimbal_cmd)
        ref = np.array(q_ref, dtype=float)
        ref[self._gimbal_idx] = self.gimbal_cmd
        return ref, lam, f

    def servo_torque(
        self, q_joints: FloatArray, qd_joints: FloatArray, ref: FloatArray
    ) -> FloatArray:
        """kp (ref − q) − kd q̇ [N·m]: the servo torque at the start of the step (logged)."""
        return self.kp * (ref - q_joints) - self.kd * qd_joints


def record_is_plain(cls: type = FlightStepRecord) -> bool:
    """Whether instances of the dataclass ``cls`` are plain data — its generated ``__init__``
    stores its keyword arguments in the instance ``__dict__`` and nothing else (no
    ``__post_init__``, not frozen, no ``__slots__``) —, so that :func:`fast_record` builds the
    same :class:`FlightStepRecord` as its ``__init__``."""
    return (
        dataclasses.is_dataclass(cls)
        and not cls.__dataclass_params__.frozen  # type: ignore[attr-defined]
        and not hasattr(cls, "__post_init__")
        and all("__slots__" not in vars(c) for c in cls.__mro__)
    )


def record_fields_match(values: dict[str, Any]) -> bool:
    """Whether ``values`` names every field of :class:`FlightStepRecord`, in the fields' order
    (what :func:`fast_record` needs; the ``__init__`` would also fill defaults and reject unknown
    names)."""
    return list(values) == [f.name for f in dataclasses.fields(FlightStepRecord)]


def fast_record(values: dict[str, Any]) -> FlightStepRecord:
    """``FlightStepRecord(**values)`` without the call of its generated ``__init__`` (37 keyword
    arguments matched and stored one by one: ~3 µs of a 1 kHz cycle; this: ~0.3 µs): a new
    instance whose ``__dict__`` is ``values`` — for a :func:`record_is_plain` class and values
    that :func:`record_fields_match`, the same object ``__init__`` would build."""
    rec: FlightStepRecord = object.__new__(FlightStepRecord)
    rec.__dict__ = values
    return rec


def slow_record(values: dict[str, Any]) -> FlightStepRecord:
    """``FlightStepRecord(**values)`` (the reference of :func:`fast_record`)."""
    return FlightStepRecord(**values)


def gemv_of(terms: FlightTerms) -> Callable[[FloatArray, FloatArray], FloatArray]:
    """The matrix–vector product of the loop for the layout of ``terms``' matrices: ``np.dot``
    when they are C-contiguous — the same BLAS gemv call as ``@`` (``np.matmul``), so the same
    numbers bit for bit, without the matmul ufunc's ~0.3 µs of dispatch —, else ``np.matmul``
    (for other layouts the two may call different gemv kernels)."""
    matrices = (terms.mass_matrix, terms.thrust_map_axis, terms.ee_jacobian_world)
    if all(m.flags.c_contiguous for m in matrices):
        return np.dot
    return np.matmul


def _progress_steps(n: int) -> Iterator[int]:
    """The cycle counts 1..n at which the progress callback is called: every
    :data:`PROGRESS_EVERY` cycles, and the last."""
    yield from range(PROGRESS_EVERY, n, PROGRESS_EVERY)
    yield n


def _diverged(t: float, err: float) -> SimulationDivergedError:
    """The error of a state that fails :func:`state_error`'s check at time t [s]."""
    if err < 0.0:
        return SimulationDivergedError(f"t={t:.4f} s: flight: non-finite state")
    return SimulationDivergedError(
        f"t={t:.4f} s: flight: the base left its target by {err:.3g} m "
        f"(allowed: {MAX_BASE_ERROR:g} m)"
    )


def run_flight_simulation(
    s: Scenario,
    sink: StepSink,
    progress: Progress | None = None,
    *,
    plan_ahead: bool = True,
    setup: FlightSetup | None = None,
) -> FlightSimOutcome:
    """Simulate the flight scenario in DART; one :class:`FlightStepRecord` per cycle.

    ``plan_ahead``: the joint references are planned ahead of the cycles in blocks
    (:class:`~dynarm_cli.pipeline.flight_setup.JointReferencePlan`; the default); ``False`` steps
    the planner inside every cycle instead (the reference path: the same log). ``setup``: the
    run's fresh :func:`flight_sim_setup` of ``s`` when the caller built it already (for the log's
    metadata), else it is built here.
    """
    from dynarm_cli.sim.dart_flyer import DartFlyer

    if setup is None:
        setup = flight_sim_setup(s)
    direction_every = direction_cycles(s)  # flight.direction_rate_hz
    fm, robot = setup.model, setup.robot
    times = setup.times
    pos_t, vel_t, acc_t = setup.trajectory.sample_many(times)
    base_pos = setup.base_position
    gi = np.asarray(robot.vectoring_idx, dtype=np.intp)
    sk = np.asarray(robot.skeleton_idx, dtype=np.int64)
    plan = JointReferencePlan(setup.planner, base_pos, pos_t, vel_t, acc_t, times)
    jr0 = plan.first
    q = fm.configuration(jr0.q_des, base_pos)
    v = np.zeros(fm.nv)
    integrator = BaseIntegrator(setup.base_gains, 1.0 / s.rate_hz)  # flight.base_ki
    ctrl = FlightController(
        fm,
        setup.weights,
        setup.limits,
        jr0.q_des,
        setup.base_target,
        FlightControllerSettings(
            base_gains=setup.base_gains,
            form=setup.form,
            solver=setup.solver,
            skip_qp_when_inactive=s.flight.qp_shortcut,
        ),
        integrator,
    )
    ctrl.step(q, v)  # hover directions → gimbal commands at the start
    integrator.reset()
    qj = jr0.q_des.copy()
    qj[gi] = ctrl.gimbal_command
    q = fm.configuration(qj, base_pos)
    baseline = None
    if s.flight.controller == "multirotor":
        names = robot.joint_names
        kp = per_name_vector(s, "sim.joint_pd.kp", s.sim.joint_pd.kp, names, 0.0)
        kd = per_name_vector(s, "sim.joint_pd.kd", s.sim.joint_pd.kd, names, 0.0)
        gkp = per_name_vector(s, "sim.gimbal_pd.kp", s.sim.gimbal_pd.kp, names, 0.0)
        gkd = per_name_vector(s, "sim.gimbal_pd.kd", s.sim.gimbal_pd.kd, names, 0.0)
        kp[gi], kd[gi] = gkp[gi], gkd[gi]
        baseline = MultirotorBaseline(setup, kp, kd, integrator)
        baseline.gimbal_cmd = ctrl.gimbal_command.copy()
    cfg = s.sim
    mismatch = cfg.model_mismatch
    sim = DartFlyer(robot, s.rate_hz, mismatch.mass_scale, mismatch.inertia_scale)
    sim.set_state(q, v)
    rng = np.random.default_rng(cfg.seed)
    _, tau_peak = robot.torque_limits("peak")
    thrust_max = robot.thrust_max
    nr = len(thrust_max)
    limits, indices, carry = loop_constants(
        robot.thrust_min, thrust_max, tau_peak[sk], base_pos,
        lag_factor(cfg.rotor_time_constant, 1.0 / s.rate_hz), gi, sk,
    )  # fmt: skip
    thrust_noise = float(cfg.thrust_noise)  # sim.thrust_noise [N]: drawn each cycle if > 0
    no_noise = np.empty(0)
    no_bias = np.empty(0)
    width, vectors_shape = nr + robot.nq, (nr, 3)  # cycle_outputs' out (λ applied, q_des)
    applied_part, q_des_part = slice(0, nr), slice(nr, None)
    pose_target = np.concatenate([base_pos, [0.0, 0.0, 0.0, 1.0]])
    twist_target = np.zeros(6)
    zero_tau = np.zeros(robot.nq)
    noise = cfg.sensor_noise
    exact = not any(
        level > 0.0
        for level in (
            noise.q, noise.qd, noise.base_position, noise.base_attitude,
            noise.base_velocity, noise.base_angular_velocity,
        )
    )  # fmt: skip
    new_record = fast_record if record_is_plain() else slow_record
    dot: Callable[[FloatArray, FloatArray], FloatArray] = np.matmul  # from cycle 0: gemv_of
    n = len(times)
    report = _progress_steps(n) if progress is not None else iter(())
    next_report = next(report, -1)
    start = time.perf_counter()
    for k, t in enumerate(times.tolist()):
        q_true, v_true = sim.state()
        err = state_error(q_true, v_true, base_pos)  # −1: not finite
        if not 0.0 <= err <= MAX_BASE_ERROR:
            raise _diverged(t, err)
        if plan_ahead:
            q_ref, qd_ref, qdd_ref = plan.at(k)
        else:
            jr = setup.planner.step(EEReference(pos_t[k] - base_pos, vel_t[k], acc_t[k]), t)
            q_ref, qd_ref, qdd_ref = jr.q_des, jr.qd_des, jr.qdd_ff
        if exact:  # no sensor noise: the controller sees the true state (nothing drawn)
            q, v, noisy = q_true, v_true, False
        else:
            measured = measure(cfg, rng, q_true, v_true)
            q, v, noisy = measured.q, measured.v, measured.noisy
        terms = fm.compute(q, v)
        terms_true = fm.compute(q_true, v_true) if noisy else terms
        if k == 0:
            dot = gemv_of(terms)
        if baseline is None:
            ctrl.set_joint_reference(q_ref, qd_ref, qdd_ref)
            cmd = ctrl.step(q, v, t, terms, run_direction=k % direction_every == 0)
            tau, lam = cmd.tau, cmd.thrust
            result = cmd.applied
            status, residual, solve_time = result.status, result.residual, result.solve_time
            active, qdd = result.active_limits, result.qdd[6:]
            gimbal_cmd = cmd.gimbal_command
            # M q̈ + h on the joint rows at the q̈ the applied ID step decided (+ h: cycle_outputs)
            rnea_joints, bias = dot(terms.mass_matrix[6:], result.qdd), terms.bias
        else:
            tick = time.perf_counter()
            ref, lam, _ = baseline.step(q, v, terms, q_ref, qd_ref)
            sim.set_joint_servos(baseline.kp, baseline.kd, ref)
            tau = baseline.servo_torque(fm.joints(q), v[6:], ref)
            status, residual, solve_time = "baseline", 0.0, time.perf_counter() - tick
            active, qdd = (), np.zeros(robot.nq)
            gimbal_cmd = baseline.gimbal_cmd
            rnea_joints, bias = terms.bias[6:].copy(), no_bias  # no ID: q̈ = 0
        ee_target = pos_t[k]
        ee_pos, ee_pos_m = terms_true.ee_pos_world, terms.ee_pos_world
        out, vectors = np.empty(width), np.empty(vectors_shape)
        cycle_outputs(
            lam, rng.normal(0.0, thrust_noise, (nr,)) if thrust_noise > 0.0 else no_noise,
            terms_true.rotor_axis_world, q_ref, gimbal_cmd, rnea_joints, bias,
            q_true, q, ee_pos, ee_pos_m, ee_target, tau, limits, indices, carry, out, vectors,
        )  # fmt: skip
        lam_applied = out[applied_part]
        gen = dot(terms.thrust_map_axis[6:], lam)
        ee_vel = dot(terms_true.ee_jacobian_world, v_true)
        qj_true, qd_true, pose, twist = q_true[7:], v_true[6:], q_true[:7], v_true[:6]
        if noisy:
            ee_vel_m = dot(terms.ee_jacobian_world, v)
            qj, qd_j, pose_m, twist_m = q[7:], v[6:], q[:7], v[:6]
        else:  # the measured state is the true one: the same arrays
            ee_vel_m, qj, qd_j, pose_m, twist_m = ee_vel, qj_true, qd_true, pose, twist
        values = {  # FlightStepRecord's fields, in their order
            "q": qj,
            "qd": qd_j,
            "qdd": qdd,
            "q_des": out[q_des_part],
            "qd_des": qd_ref,
            "tau": tau,
            "tau_by_thrust": gen,
            "rnea": rnea_joints,
            "thrust": lam,
            "ee_pos": ee_pos,
            "ee_vel": ee_vel,
            "ee_pos_target": ee_target,
            "ee_vel_target": vel_t[k],
            "ee_acc_target": acc_t[k],
            "q_meas": qj,
            "qd_meas": qd_j,
            "q_true": qj_true,
            "qd_true": qd_true,
            "ee_pos_meas": ee_pos_m,
            "ee_vel_meas": ee_vel_m,
            "tau_cmd": tau,
            "thrust_cmd": lam,
            "tau_applied": tau,
            "thrust_applied": lam_applied,
            "t": t,
            "status": status,
            "solve_time": solve_time,
            "residual": residual if math.isfinite(residual) else 0.0,
            "active_limits": active,
            "flagged": False,
            "base_pose": pose,
            "base_pose_target": pose_target,
            "base_twist": twist,
            "base_twist_target": twist_target,
            "thrust_vec": vectors,
            "base_pose_meas": pose_m,
            "base_twist_meas": twist_m,
        }
        if k == 0 and not record_fields_match(values):
            new_record = slow_record  # the class has other fields: its __init__ decides
        rec = new_record(values)
        sink(rec)
        sim.apply(tau if baseline is None else zero_tau, lam_applied)
        sim.step()
        if k + 1 == next_report and progress is not None:
            progress(k + 1, n)
            next_report = next(report, -1)
    wall = time.perf_counter() - start
    plan_time = plan.plan_time
    return FlightSimOutcome(
        meta=setup.meta,
        steps=n,
        wall_time=wall - plan_time,
        sim_time=float(times[-1]),
        max_base_position_error=float(carry[0]),
        max_base_attitude_error=float(carry[1]),
        max_ee_error=float(carry[2]),
        max_thrust_ratio=float(carry[3]),
        max_torque_ratio=float(carry[4]),
        max_base_position_error_meas=float(carry[5]),
        max_base_attitude_error_meas=float(carry[6]),
        max_ee_error_meas=float(carry[7]),
        plan_time=plan_time,
    )
