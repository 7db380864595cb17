"""`dynarm plan` with a floating base: whole-body flight ID per step, integrated kinematically.

Each control step at the planned state (q, v) (free-flyer coordinates):

1. the joint references of the end-effector target with the base at its target
   (:mod:`dynarm_cli.pipeline.flight_setup`);
2. task accelerations: the base-pose PD towards the held pose, the end-effector PD towards its
   target (world frame, weight ``flight.ee_weight``), and the joint PD with the references'
   feed-forward (skeleton) or towards the gimbal command (gimbals);
3. the flight ID over thrust vectors (:class:`~dynarm_cli.control.flight_qp.FlightID`,
   ``thrust_model="vector"``) decides q̈ — base rows included — τ and f under every limit, and
   holds M q̈ + h = Sᵀτ + B f on all rows (``residual``);
4. q̈ is integrated (semi-implicit Euler on the configuration manifold, ``pin.integrate``) into
   the next planned state.

The gimbal joints in q follow the angles that point each rotor along its f (a servo PD at the
scenario's ``flight`` gains of the controller); in the vector model the thrust a rotor exerts
does not depend on them, so the planned dynamics hold whatever their lag.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from dynarm_cli.control.flight_qp import FlightID
from dynarm_cli.control.flight_steering import GimbalSteering
from dynarm_cli.control.flight_tasks import base_acceleration_target, ee_acceleration_target
from dynarm_cli.control.flight_types import FlightIDResult, FlightTargets
from dynarm_cli.log.flight_channels import FlightStepRecord
from dynarm_cli.log.records import LogMeta
from dynarm_cli.model.floating import FlightModel, FlightTerms
from dynarm_cli.pipeline.flight_setup import FlightSetup, flight_setup
from dynarm_cli.pipeline.plan import Progress, StepSink
from dynarm_cli.scenario import Scenario
from dynarm_cli.trajectory import EEReference

FloatArray = NDArray[np.float64]
#: Joint PD of the planned motion [1/s², 1/s] (skeleton) and of the gimbals.
JOINT_KP, JOINT_KD = 100.0, 20.0
GIMBAL_KP, GIMBAL_KD = 400.0, 40.0
#: End-effector PD of the flight ID's end-effector task [1/s², 1/s].
EE_KP, EE_KD = 100.0, 20.0


@dataclass(frozen=True)
class FlightPlanOutcome:
    """What a flight plan did: its metadata, step count and worst residual [N, N·m]."""

    meta: LogMeta
    steps: int
    max_residual: float
    max_base_position_error: float  # [m]
    max_base_attitude_error: float  # [rad]
    max_ee_error: float  # [m]


def prepare_flight_plan(s: Scenario) -> LogMeta:
    """Build and check everything a flight plan needs; its log metadata."""
    return flight_setup(s, "plan").meta


def gimbal_commands(
    model: FlightModel, terms: FlightTerms, thrust: FloatArray, previous: FloatArray
) -> FloatArray:
    """Gimbal angles (robot vectoring-joint order) [rad] pointing each rotor along its f_i;
    a rotor asked for < 0.5 N keeps its ``previous`` angles. Clipped to the joint limits
    (:class:`~dynarm_cli.control.flight_steering.GimbalSteering`)."""
    out = np.array(previous, dtype=float)
    GimbalSteering(model).update(terms.nominal_axis_world, terms.roll_axis_world, thrust, out)
    return out


def run_flight_plan(
    s: Scenario,
    sink: StepSink,
    progress: Progress | None = None,
    *,
    setup: FlightSetup | None = None,
) -> FlightPlanOutcome:
    """Plan the flight scenario and push one record (and its flight extras) per step to ``sink``.

    Raises :class:`~dynarm_cli.errors.FlightInfeasibleError` with the time of a step no
    (q̈, τ, f) within the limits meets. ``setup``: the run's fresh ``flight_setup(s, "plan")``
    when the caller built it already (for the log's metadata), else it is built here.
    """
    if setup is None:
        setup = flight_setup(s, "plan")
    fm, robot = setup.model, setup.robot
    ident = FlightID(
        fm, setup.weights, setup.limits, "vector", setup.form, setup.solver, hard_tasks=()
    )
    times = setup.times
    pos, vel, acc = setup.trajectory.sample_many(times)
    base_pos = setup.base_position
    gi = list(robot.vectoring_idx)
    q = setup.q0.copy()
    v = np.zeros(fm.nv)
    gimbal_cmd = np.zeros(len(gi))
    dt = 1.0 / s.rate_hz
    worst = {"res": 0.0, "pos": 0.0, "rot": 0.0, "ee": 0.0}
    n = len(times)
    for k, t in enumerate(times):
        jr = setup.planner.step(EEReference(pos[k] - base_pos, vel[k], acc[k]), float(t))
        if k == 0:  # start on the reference, at rest, gimbals along the hover directions
            q = fm.configuration(jr.q_des, base_pos)
        terms = fm.compute(q, v)
        bpos, R = fm.base_pose(q)
        qj, qdj = fm.joints(q), v[6:]
        if k == 0:
            first = _solve(ident, setup, terms, q, v, jr.q_des, jr.qd_des, jr.qdd_ff, None, t)
            gimbal_cmd = gimbal_commands(fm, terms, first.thrust, qj[gi])
            qj = qj.copy()
            qj[gi] = gimbal_cmd
            q = fm.configuration(qj, base_pos)
            terms = fm.compute(q, v)
        ee_vel = terms.ee_jacobian_world @ v
        a_ee = ee_acceleration_target(
            terms.ee_pos_world, ee_vel, pos[k], vel[k], acc[k], EE_KP, EE_KD
        )
        res = _solve(ident, setup, terms, q, v, jr.q_des, jr.qd_des, jr.qdd_ff, a_ee, t, gimbal_cmd)
        gimbal_cmd = gimbal_commands(fm, terms, res.thrust, gimbal_cmd)
        rnea = terms.mass_matrix @ res.qdd + terms.bias
        by_thrust = terms.thrust_map_vector @ res.thrust.reshape(-1)
        rec = FlightStepRecord(
            t=float(t),
            q=qj,
            qd=qdj.copy(),
            qdd=res.qdd[6:].copy(),
            q_des=_with_gimbals(jr.q_des, gi, gimbal_cmd),
            qd_des=jr.qd_des,
            tau=res.tau,
            tau_by_thrust=by_thrust[6:],
            rnea=rnea[6:],
            thrust=res.thrust_magnitude,
            ee_pos=terms.ee_pos_world,
            ee_vel=ee_vel,
            ee_pos_target=pos[k],
            ee_vel_target=vel[k],
            ee_acc_target=acc[k],
            status=res.status,
            solve_time=res.solve_time,
            residual=res.residual,
            active_limits=res.active_limits,
            flagged=False,
            base_pose=np.array(q[:7]),
            base_pose_target=np.concatenate([base_pos, [0.0, 0.0, 0.0, 1.0]]),
            base_twist=np.array(v[:6]),
            base_twist_target=np.zeros(6),
            thrust_vec=res.thrust.copy(),
        )
        sink(rec)
        worst["res"] = max(worst["res"], res.residual)
        worst["pos"] = max(worst["pos"], float(np.linalg.norm(bpos - base_pos)))
        worst["rot"] = max(worst["rot"], float(np.linalg.norm(pin.log3(R))))
        worst["ee"] = max(worst["ee"], float(np.linalg.norm(terms.ee_pos_world - pos[k])))
        # Semi-implicit Euler on the manifold: v ← v + q̈ dt, q ← q ⊕ v dt.
        v = v + res.qdd * dt
        q = np.array(pin.integrate(fm.model, q, v * dt))
        if progress is not None:
            progress(k + 1, n)
    return FlightPlanOutcome(
        meta=setup.meta,
        steps=n,
        max_residual=worst["res"],
        max_base_position_error=worst["pos"],
        max_base_attitude_error=worst["rot"],
        max_ee_error=worst["ee"],
    )


def _with_gimbals(
    q_des: FloatArray, gi: list[int] | tuple[int, ...], cmd: FloatArray
) -> FloatArray:
    out = np.array(q_des, dtype=float)
    out[list(gi)] = cmd
    return out


def _solve(
    ident: FlightID,
    setup: FlightSetup,
    terms: FlightTerms,
    q: FloatArray,
    v: FloatArray,
    q_ref: FloatArray,
    qd_ref: FloatArray,
    qdd_ref: FloatArray,
    a_ee: FloatArray | None,
    t: float,
    gimbal_cmd: FloatArray | None = None,
) -> FlightIDResult:
    fm, robot = setup.model, setup.robot
    bpos, R = fm.base_pose(q)
    a_base = base_acceleration_target(bpos, R, v[:6], setup.base_target, setup.base_gains)
    qj, qdj = fm.joints(q), v[6:]
    sk, gi = list(robot.skeleton_idx), list(robot.vectoring_idx)
    a_j = np.zeros(robot.nq)
    a_j[sk] = qdd_ref[sk] + JOINT_KP * (q_ref[sk] - qj[sk]) + JOINT_KD * (qd_ref[sk] - qdj[sk])
    if gimbal_cmd is not None:
        a_j[gi] = GIMBAL_KP * (gimbal_cmd - qj[gi]) - GIMBAL_KD * qdj[gi]
    return ident.solve(terms, FlightTargets(base=a_base, ee=a_ee, joints=a_j), float(t))
