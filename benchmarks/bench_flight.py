"""Flight ID-step benchmark (issue #15): the whole-body flight step beside the fixed-base step.

Run: ``python benchmarks/bench_flight.py [--repeat N] [--states N]``. On dynarm3 (12 joints,
3 gimballed rotors) hovering in its deformed posture, at seeded random states around it (joint
angles ±0.05 rad, gimbals ±0.2 rad, base tilt ±3°, small twists and joint rates), prints the
median and p95 [µs] per step of

* ``flight terms``: :meth:`FlightModel.compute` (M, h, both rotor maps, axes, end-effector terms);
* ``flight cone``: :meth:`FlightID.solve` of the flight controller's direction stage (thrust
  vectors, ‖f‖ ≤ λ_max and the gimbal range as second-order cones, Clarabel updated in place),
  condensed to the 9 thrust components (the default), the torque rows screened (solved without
  them first; the last lines count the steps solved again with them);
* ``flight polyhedral``: the same QP with the polyhedral thrust set, daqp's own API;
* ``flight axis``: the controller's applied stage (thrust along each rotor's actual +z, the
  gimbal servo task in it; 3 unknowns condensed) through the controller's solver (Clarabel) and
  through daqp;
* ``flight cone (shortcut)``: the direction stage as the flight controller runs it by default
  (``flight.qp_shortcut``): no backend when the optimum under the equality rows is inside every
  limit (the other rows time the backends every step);
* ``(full)``: the same QPs over the full x = (q̈, τ, f) (``condensed=False``, the reference);
* ``... + terms``: the same with the terms of the step;
* ``fixed-base step``: terms + :class:`TorqueThrustID` solve (daqp/reduced, the default) on the
  Fig. 5 case C task's planned states (docs/performance.md's 13 µs);
* ``authors (OSQP)``: the yardstick of ``bench_id.py`` (the authors' fixed-base formulation).

All methods run interleaved — at each state every method once — so a busy phase of the shared
machine hits them alike: the ratios (flight / fixed-base step) are side by side. ``norm.`` scales
each median by 69 µs / the authors' median (the issue's prototype machine, as ``bench_id.py``).
The last lines compare the condensed steps with the full formulation's (max |Δf| [N] over the
states) and daqp's own API with qpsolvers' daqp; the cone form against the polyhedral one is a
different set and is not compared here.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_id import PROTOTYPE_AUTHORS_US, AuthorsOSQP

from dynarm_cli.control.flight_controller import FlightController, FlightControllerSettings
from dynarm_cli.control.flight_qp import FlightID
from dynarm_cli.control.flight_tasks import BaseTarget, base_acceleration_target
from dynarm_cli.control.flight_types import (
    FlightLimits,
    FlightTargets,
    FlightWeights,
)
from dynarm_cli.control.id_qp import TorqueThrustID
from dynarm_cli.log.records import StepRecord
from dynarm_cli.model.dynamics import compute_dynamics_terms
from dynarm_cli.model.floating import FlightModel, FlightTerms
from dynarm_cli.pipeline.build import id_limits, id_weights, load_robot
from dynarm_cli.pipeline.plan import run_plan
from dynarm_cli.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
#: dynarm3's hover posture of tests/test_flight_qp.py: centre of mass between the rotors.
HOVER_POSTURE = {"joint1_pitch": 0.2, "joint2_yaw": 2.0, "joint3_yaw": 2.0}
#: The issue's targets per flight step [µs], read with the step's terms (as the fixed-base row).
TARGET_US = {"flight cone + terms": 100.0, "flight polyhedral + terms": 40.0}


class FlightState:
    """One seeded state: (q, v), its terms and the direction stage's targets."""

    def __init__(self, ctrl: FlightController, q: np.ndarray, v: np.ndarray) -> None:
        fm = ctrl.model
        self.q, self.v = q, v
        self.terms: FlightTerms = fm.compute(q, v)
        pos, R = fm.base_pose(q)
        base = base_acceleration_target(pos, R, v[:6], ctrl.base_target, ctrl.settings.base_gains)
        joints = ctrl._joint_targets(fm.joints(q), np.asarray(v[6:]))
        self.targets = FlightTargets(base=base, joints=joints)  # both stages' targets


def flight_states(ctrl: FlightController, count: int, seed: int = 0) -> list[FlightState]:
    fm, rng = ctrl.model, np.random.default_rng(seed)
    robot = fm.robot
    out = []
    for _ in range(count):
        qj = ctrl.joint_reference + rng.uniform(-0.05, 0.05, fm.n_joints)
        qj[robot.vectoring_idx] = rng.uniform(-0.2, 0.2, len(robot.vectoring_idx))
        tilt = rng.uniform(-0.026, 0.026, 3)  # half-angles: ±3° of tilt
        quat = np.concatenate([np.sin(tilt), [1.0]])
        q = fm.configuration(qj, np.array([0.0, 0.0, 1.5]) + rng.normal(0, 0.01, 3), quat)
        v = np.concatenate([rng.normal(0, 0.05, 6), rng.normal(0, 0.1, fm.n_joints)])
        out.append(FlightState(ctrl, q, v))
    return out


def _time_interleaved(
    methods: list[tuple[str, Callable[[int], object]]], count: int, repeat: int
) -> list[list[float]]:
    times: list[list[float]] = [[] for _ in methods]
    for _ in range(repeat):
        for k in range(count):
            for m, (_, fn) in enumerate(methods):
                t0 = time.perf_counter()
                fn(k)
                times[m].append(time.perf_counter() - t0)
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--states", type=int, default=300)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    # fixed base: the Fig. 5 case C task's planned states
    s = load_scenario(ROOT / "scenarios" / "fig5_case_C.yaml")
    robot = load_robot(s)
    recs: list[StepRecord] = []
    run_plan(s, recs.append)
    data = robot.model.createData()
    fixed = TorqueThrustID(robot, id_weights(s, robot), id_limits(s, robot), "reduced", "daqp")
    authors = AuthorsOSQP(robot, s)
    # flight: the direction stage of the flight controller, both forms
    fm = FlightModel(robot)
    w, lim = FlightWeights.uniform(fm), FlightLimits.of(fm)
    target = BaseTarget.hold(np.array([0.0, 0.0, 1.5]), np.eye(3))
    qj = robot.posture(HOVER_POSTURE)
    # the backends every step (the controller's unconstrained shortcut off): the rows time the
    # solvers; "(shortcut)" the controller's default, which skips them when no limit binds
    cone_ctrl = FlightController(
        fm, w, lim, qj, target, FlightControllerSettings(skip_qp_when_inactive=False)
    )
    cone = cone_ctrl.direction_id
    cone_short = FlightController(fm, w, lim, qj, target).direction_id
    poly = FlightID(fm, cone.weights, lim, "vector", "polyhedral", "daqp", hard_tasks=cone.hard)
    poly_ref = FlightID(fm, cone.weights, lim, "vector", "polyhedral", "daqp", hard_tasks=cone.hard)
    poly_ref.direct_api = False
    full = {
        form: FlightID(fm, cone.weights, lim, "vector", form, solver, hard_tasks=cone.hard,
                       condensed=False)
        for form, solver in (("cone", "clarabel"), ("polyhedral", "daqp"))
    }  # fmt: skip
    axis = cone_ctrl.applied_id
    axis_daqp = FlightID(fm, cone.weights, lim, "axis", "polyhedral", "daqp", hard_tasks=axis.hard)
    states = flight_states(cone_ctrl, args.states)
    n_fixed = len(recs)

    def fixed_step(k: int) -> object:
        rec = recs[k % n_fixed]
        return fixed.solve(compute_dynamics_terms(robot, data, rec.q, rec.qd, rec.qdd))

    def authors_step(k: int) -> object:
        rec = recs[k % n_fixed]
        return authors.solve(compute_dynamics_terms(robot, data, rec.q, rec.qd, rec.qdd))

    def with_terms(ident: FlightID) -> Callable[[int], object]:
        def step(k: int) -> object:
            st = states[k]
            return ident.solve(fm.compute(st.q, st.v), st.targets)

        return step

    methods: list[tuple[str, Callable[[int], object]]] = [
        ("authors (OSQP)", authors_step),
        ("fixed-base step", fixed_step),
        ("flight terms", lambda k: fm.compute(states[k].q, states[k].v)),
        ("flight cone", lambda k: cone.solve(states[k].terms, states[k].targets)),
        ("flight polyhedral", lambda k: poly.solve(states[k].terms, states[k].targets)),
        ("flight axis (clarabel)", lambda k: axis.solve(states[k].terms, states[k].targets)),
        ("flight axis (daqp)", lambda k: axis_daqp.solve(states[k].terms, states[k].targets)),
        ("flight cone (full)", lambda k: full["cone"].solve(states[k].terms, states[k].targets)),
        (
            "flight polyhedral (full)",
            lambda k: full["polyhedral"].solve(states[k].terms, states[k].targets),
        ),
        ("flight cone + terms", with_terms(cone)),
        ("flight cone (shortcut)", lambda k: cone_short.solve(states[k].terms, states[k].targets)),
        ("flight polyhedral + terms", with_terms(poly)),
    ]

    # correctness: the fast polyhedral path against qpsolvers' daqp, the condensed steps against
    # the full formulation, at every state
    def max_dthrust(a: FlightID, b: FlightID) -> float:
        return max(
            float(
                np.abs(
                    a.solve(st.terms, st.targets).thrust - b.solve(st.terms, st.targets).thrust
                ).max()
            )
            for st in states
        )

    axis_full = FlightID(fm, cone.weights, lim, "axis", "polyhedral", "daqp",
                         hard_tasks=axis.hard, condensed=False)  # fmt: skip
    checks = {
        "polyhedral, daqp's own API vs qpsolvers' daqp": max_dthrust(poly, poly_ref),
        "cone, condensed vs full (Clarabel)": max_dthrust(cone, full["cone"]),
        "polyhedral, condensed vs full (daqp)": max_dthrust(poly, full["polyhedral"]),
        "axis, condensed vs full (daqp)": max_dthrust(axis_daqp, axis_full),
    }
    for _, fn in methods:  # warm-up: numba's cached kernels, Clarabel's first setup
        fn(0)
    cone.screen_fallbacks = axis.screen_fallbacks = 0
    times = _time_interleaved(methods, len(states), args.repeat)
    med = {name: float(np.median(t)) * 1e6 for (name, _), t in zip(methods, times, strict=True)}
    scale = PROTOTYPE_AUTHORS_US / med["authors (OSQP)"]
    print(
        f"Flight ID step on dynarm3 (nv {fm.nv}, {fm.nr} gimballed rotors), {len(states)} seeded "
        f"states × {args.repeat}, interleaved with the fixed-base step (Fig. 5 case C)"
    )
    print(
        "median, p95 [µs]; ratio = median / the fixed-base step's; norm. = median × "
        f"{PROTOTYPE_AUTHORS_US:.0f} µs / authors' median (prototype machine); target [µs]"
    )
    print(f"{'method':28s} {'median':>8s} {'p95':>8s} {'ratio':>7s} {'norm.':>8s} {'target':>7s}")
    base = med["fixed-base step"]
    for (name, _), t in zip(methods, times, strict=True):
        p95 = float(np.percentile(t, 95)) * 1e6
        goal = TARGET_US.get(name)
        goal_s = f"{goal:7.0f}" if goal else " " * 7
        print(
            f"{name:28s} {med[name]:8.1f} {p95:8.1f} {med[name] / base:7.2f} "
            f"{med[name] * scale:8.1f} {goal_s}"
        )
    for label, dx in checks.items():
        print(f"{label}: max |Δf| = {dx:.1e} N")
    shortcut_taken = sum(cone_short.solve(st.terms, st.targets).status == "unconstrained"
                         for st in states)  # fmt: skip
    print(
        f"cone (shortcut): {shortcut_taken} of {len(states)} states skip the backend (no limit "
        f"binds); max |Δf| against the cone row = {max_dthrust(cone_short, cone):.1e} N"
    )
    for label, ident, calls in (("cone", cone, 2), ("axis (clarabel)", axis, 1)):
        print(
            f"{label}: {ident.screen_fallbacks} of {calls * len(states) * args.repeat} timed steps "
            "solved again with the torque rows (a torque within 1e-6 of its limit without them)"
        )
    # for run_all.py's table: prototype-scale medians [µs] and the ratios to the fixed-base step
    names = (
        ("cone", "flight cone"),
        ("polyhedral", "flight polyhedral"),
        ("axis", "flight axis (clarabel)"),
        ("axis_daqp", "flight axis (daqp)"),
    )
    for key, name in names:
        print(f"RESULT flight_{key}_norm_us={med[name] * scale:.4g}")
        print(f"RESULT flight_{key}_ratio={med[name] / base:.4g}")
    for key in ("cone", "polyhedral"):  # the whole step, as the fixed-base row counts its own
        name = f"flight {key} + terms"
        print(f"RESULT flight_{key}_terms_norm_us={med[name] * scale:.4g}")
        print(f"RESULT flight_{key}_terms_ratio={med[name] / base:.4g}")


if __name__ == "__main__":
    main()
