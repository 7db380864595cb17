"""`dynarm simulate`: the control system of Fig. 3 against DART (paper Sec. IV-B, V-C).

Every control cycle, from the measured state (optionally noisy):
IK / joint references → eq. (7) → feed-forward (ID QP or a Table I baseline) → joint PD →
saturation → rotor lag and noise → DART steps until the next cycle. The same planner and ID code
as ``dynarm plan`` run online; nothing is replayed from a precomputed plan.

Divergence (non-finite state, a joint beyond its limit by ``sim.joint_limit_margin``, the end
effector farther than ``sim.max_ee_error`` from its target, more than ``sim.max_flagged_steps``
consecutive least-violation steps) raises
:class:`SimulationDivergedError`; the steps logged so far stay in the sink's log.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from dynarm_cli.control.controllers import (
    FeedforwardPolicy,
    JointPDGains,
    JointTorqueController,
    ee_state,
)
from dynarm_cli.errors import ScenarioError, SimulationDivergedError
from dynarm_cli.log.records import LogMeta, StepRecord
from dynarm_cli.model.dynamics import DynamicsTerms, compute_dynamics_terms
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.pipeline.build import (
    build_id,
    build_trajectory,
    initial_posture,
    load_robot,
    log_meta,
    per_name_vector,
    planner_settings,
)
from dynarm_cli.pipeline.plan import Progress, StepSink, check_plan_inputs, step_times
from dynarm_cli.planning.joint_planner import JointPlanner
from dynarm_cli.planning.targets import ClosedLoopPlanner, closed_loop_planner_supported
from dynarm_cli.scenario import Scenario
from dynarm_cli.trajectory import EEReference


@dataclass(frozen=True)
class SimOutcome:
    """What a simulation did."""

    meta: LogMeta
    steps: int
    wall_time: float  # [s] controller + engine, excluding set-up and the plan ahead
    sim_time: float  # [s]
    plan_time: float = 0.0  # [s] the targets planned ahead of the cycles (IK, eq. (8) geometry)

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second of the closed loop."""
        return self.sim_time / self.wall_time if self.wall_time > 0 else float("inf")

    @property
    def real_time_factor_with_plan(self) -> float:
        """Simulated seconds per wall-clock second of the closed loop and the plan ahead."""
        total = self.wall_time + self.plan_time
        return self.sim_time / total if total > 0 else float("inf")


def _pd_gains(s: Scenario, robot: RobotModel) -> JointPDGains:
    names = robot.joint_names
    kp = per_name_vector(s, "sim.joint_pd.kp", s.sim.joint_pd.kp, names, 0.0)
    kd = per_name_vector(s, "sim.joint_pd.kd", s.sim.joint_pd.kd, names, 0.0)
    gkp = per_name_vector(s, "sim.gimbal_pd.kp", s.sim.gimbal_pd.kp, names, 0.0)
    gkd = per_name_vector(s, "sim.gimbal_pd.kd", s.sim.gimbal_pd.kd, names, 0.0)
    vi = robot.vectoring_idx
    kp[vi], kd[vi] = gkp[vi], gkd[vi]
    return JointPDGains(kp=kp, kd=kd)


def substeps(s: Scenario) -> int:
    """Physics steps per control cycle (``sim.step_hz / rate_hz``, an integer)."""
    ratio = s.sim.step_hz / s.rate_hz
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-9 * ratio:
        raise ScenarioError(
            f"{s.source}: sim.step_hz: {s.sim.step_hz:g} Hz must be an integer multiple of "
            f"rate_hz {s.rate_hz:g} Hz"
        )
    return n


def check_fixed_base_noise(s: Scenario) -> None:
    """Refuse base-state noise on a fixed base (it has no base state to measure)."""
    noise = s.sim.sensor_noise
    for key in ("base_position", "base_attitude", "base_velocity", "base_angular_velocity"):
        if getattr(noise, key) != 0.0:
            raise ScenarioError(
                f"{s.source}: sim.sensor_noise.{key}: {getattr(noise, key):g} needs base: "
                "floating (allowed with a fixed base: 0)"
            )


def prepare_simulation(s: Scenario) -> LogMeta:
    """Check everything a simulation needs without running it."""
    check_fixed_base_noise(s)
    robot = check_plan_inputs(s)
    _pd_gains(s, robot)
    substeps(s)
    return log_meta(s, robot, "sim")


def run_simulation(
    s: Scenario,
    sink: StepSink,
    progress: Progress | None = None,
    *,
    per_cycle_planner: bool = False,
) -> SimOutcome:
    """Simulate the scenario in closed loop; one :class:`StepRecord` per control cycle.

    The joint planner's measured-state-independent part (IK, eq. (8) geometry at q_des) is planned
    ahead in blocks and the rest runs per cycle with B(q) in one kinematics pass
    (:class:`~dynarm_cli.planning.targets.ClosedLoopPlanner`). ``per_cycle_planner`` (or planner
    options it does not cover) runs :meth:`JointPlanner.step` and
    :func:`compute_dynamics_terms` every cycle instead: the same log to rounding (tests: 1e-9).
    """
    import pinocchio as pin

    from dynarm_cli.sim.dart_sim import DartArm
    from dynarm_cli.sim.guards import STATE_NOT_FINITE, STATE_OK, check_state

    check_fixed_base_noise(s)
    robot = load_robot(s)
    cfg = s.sim
    ident = build_id(s, robot)
    settings = planner_settings(s, robot)
    traj = build_trajectory(s)
    n_sub = substeps(s)
    meta = log_meta(s, robot, "sim")
    times = step_times(s, traj)
    pos, vel, acc = traj.sample_many(times)
    model = robot.model

    # Initial state: the planned state at t = 0 (IK from the seed, eq. (8) gimbals).
    seed = initial_posture(s, robot)
    start = JointPlanner(robot, settings, seed).step(EEReference(pos[0], vel[0], acc[0]), 0.0)
    arm = DartArm(
        robot,
        cfg.step_hz,
        mass_scale=cfg.model_mismatch.mass_scale,
        inertia_scale=cfg.model_mismatch.inertia_scale,
    )
    arm.set_state(start.q_des, start.qd_des)
    fast = not per_cycle_planner and closed_loop_planner_supported(robot, settings)
    planner = JointPlanner(robot, settings, start.q_des)
    loop_planner = (
        ClosedLoopPlanner(robot, settings, start.q_des, pos, vel, acc, times) if fast else None
    )
    refs = [] if fast else [EEReference(pos[k], vel[k], acc[k]) for k in range(len(times))]
    noise_q, noise_qd, noise_thrust = cfg.sensor_noise.q, cfg.sensor_noise.qd, cfg.thrust_noise
    policy = FeedforwardPolicy(robot, cfg.controller, ident)
    limit = robot.torque_peak if cfg.actuator_limits == "peak" else robot.torque_rated
    joints = JointTorqueController(robot, _pd_gains(s, robot), limit, cfg.gimbal_feedforward)
    rng = np.random.default_rng(cfg.seed)
    data = robot.model.createData()
    ee_data = robot.model.createData()
    lam_lo, lam_hi = robot.thrust_min, robot.thrust_max
    ctrl_dt = 1.0 / s.rate_hz
    lag = cfg.rotor_time_constant
    alpha = 1.0 if lag == 0.0 else (1.0 / s.sim.step_hz) / (lag + 1.0 / s.sim.step_hz)
    q_lo = robot.q_lower - cfg.joint_limit_margin
    q_hi = robot.q_upper + cfg.joint_limit_margin
    lam_state: np.ndarray | None = None
    direct_thrust = n_sub == 1 and alpha == 1.0 and noise_thrust == 0.0
    direct_id = cfg.controller == "integrated"
    flagged_run = 0
    wall = 0.0
    # Bound methods and Python floats, looked up and converted once (~1 µs per cycle).
    clock, read_state, apply, step = time.perf_counter, arm.state, arm.apply, arm.step
    rnea, solve, command = pin.rnea, ident.solve, joints.command
    cycle = None if loop_planner is None else loop_planner.cycle
    for k, t in enumerate(times.tolist()):
        t0 = clock()
        q_true, qd_true = read_state()
        bad = check_state(q_true, qd_true, q_lo, q_hi)
        if bad == STATE_NOT_FINITE:
            raise SimulationDivergedError(f"t={t:.4f} s: the simulated state is not finite")
        if bad != STATE_OK:
            name = robot.joint_names[bad]
            raise SimulationDivergedError(
                f"t={t:.4f} s: joint {name} at {q_true[bad]:.3f} rad is beyond its limits "
                f"[{robot.q_lower[bad]:.3f}, {robot.q_upper[bad]:.3f}] rad by more than "
                f"sim.joint_limit_margin {cfg.joint_limit_margin:g} rad"
            )
        q_m, qd_m = q_true, qd_true
        if noise_q > 0.0:
            q_m = q_true + rng.normal(0.0, noise_q, robot.nq)
        if noise_qd > 0.0:
            qd_m = qd_true + rng.normal(0.0, noise_qd, robot.nq)
        if cycle is not None:
            cyc = cycle(k, q_m, qd_m)
            q_des, qd_des, qdd_des = cyc.q_des, cyc.qd_des, cyc.qdd_des
            terms = DynamicsTerms(rnea(model, data, q_m, qd_m, qdd_des), cyc.thrust_map)
        else:
            jr = planner.step(refs[k], t, q=q_m, qd=qd_m)
            q_des, qd_des, qdd_des = jr.q_des, jr.qd_des, jr.qdd_des
            terms = compute_dynamics_terms(robot, data, q_m, qd_m, qdd_des)
        if direct_id:  # integrated: FeedforwardPolicy.compute is the ID's result itself
            res = solve(terms, t)
            tau_ff, thrust_cmd = res.tau, res.thrust
        else:
            ff = policy.compute(terms, q_m, t)
            res, tau_ff, thrust_cmd = ff.result, ff.tau, ff.thrust
        flagged_run = flagged_run + 1 if res.flagged else 0
        if flagged_run > cfg.max_flagged_steps:
            raise SimulationDivergedError(
                f"t={t:.4f} s: the ID found no solution within the limits for "
                f"{flagged_run} consecutive steps (sim.max_flagged_steps {cfg.max_flagged_steps}); "
                f"binding limits: {', '.join(res.active_limits)}"
            )
        tau_cmd, tau_applied = command(tau_ff, q_des, qd_des, q_m, qd_m)
        target = np.minimum(np.maximum(thrust_cmd, lam_lo), lam_hi)
        if direct_thrust:  # one physics step, no rotor lag, no thrust noise
            apply(tau_applied, target)
            step()
            thrust_applied = target
        else:
            if lam_state is None:
                lam_state = target.copy()
            thrust_sum = np.zeros(robot.nr)
            for _ in range(n_sub):
                # first-order rotor lag (alpha = 1: none), then thrust noise
                lam_state = target if alpha == 1.0 else lam_state + alpha * (target - lam_state)
                applied = lam_state
                if noise_thrust > 0.0:
                    applied = np.clip(
                        lam_state + rng.normal(0.0, noise_thrust, robot.nr), lam_lo, lam_hi
                    )
                apply(tau_applied, applied)
                step()
                thrust_sum += applied
            thrust_applied = thrust_sum / n_sub if n_sub > 1 else thrust_sum
        wall += clock() - t0
        noiseless = q_m is q_true and qd_m is qd_true
        # what the robot would compute from its sensors (the same arrays without sensor noise)
        if cycle is not None:
            ee_pos_m, ee_vel_m = cyc.ee_pos_world, cyc.ee_vel_world
            ee_pos, ee_vel = (
                (ee_pos_m, ee_vel_m) if noiseless else ee_state(robot, ee_data, q_true, qd_true)
            )
        else:
            ee_pos, ee_vel = ee_state(robot, ee_data, q_true, qd_true)
            ee_pos_m, ee_vel_m = (
                (ee_pos, ee_vel) if noiseless else ee_state(robot, ee_data, q_m, qd_m)
            )
        ee_delta = ee_pos - pos[k]
        ee_err = math.sqrt(float(ee_delta @ ee_delta))
        if ee_err > cfg.max_ee_error:
            raise SimulationDivergedError(
                f"t={t:.4f} s: end-effector error {ee_err:.3f} m exceeds sim.max_ee_error "
                f"{cfg.max_ee_error:g} m"
            )
        sink(
            StepRecord(
                t=t,
                q=q_m,
                qd=qd_m,
                qdd=qdd_des,
                q_des=q_des,
                qd_des=qd_des,
                tau=res.tau,
                tau_by_thrust=res.tau_by_thrust,
                rnea=res.rnea,
                thrust=res.thrust,
                ee_pos=ee_pos,
                ee_vel=ee_vel,
                ee_pos_target=pos[k],
                ee_vel_target=vel[k],
                ee_acc_target=acc[k],
                status=res.status,
                solve_time=res.solve_time,
                residual=res.residual,
                active_limits=res.active_limits,
                flagged=res.flagged,
                q_meas=q_m,
                qd_meas=qd_m,
                q_true=q_true,
                qd_true=qd_true,
                ee_pos_meas=ee_pos_m,
                ee_vel_meas=ee_vel_m,
                tau_cmd=tau_cmd,
                thrust_cmd=thrust_cmd,
                tau_applied=tau_applied,
                thrust_applied=thrust_applied,
            )
        )
        if progress is not None:
            progress(k + 1, len(times))
    # The blocks of targets were planned inside the timed cycles that needed them.
    plan_time = 0.0 if loop_planner is None else loop_planner.plan_time
    return SimOutcome(
        meta=meta,
        steps=len(times),
        wall_time=wall - plan_time,
        sim_time=len(times) * ctrl_dt,
        plan_time=plan_time,
    )
