"""Simulation benchmark: closed-loop real-time factor at 1 kHz and DART stepping alone.

Run: ``python benchmarks/bench_sim.py [--repeat N]``. For the Fig. 5 min-jerk and the Fig. 8/9
figure-eight tasks, prints the median over N runs of

* closed loop: controller (per-cycle planner, RNEA, ID, PD) + DART, no log I/O — real-time factor,
  without and with the targets planned ahead of the cycles (IK, eq. (8) geometry; its µs/step);
* DART alone: ``apply`` + ``world.step`` replaying the closed loop's applied commands from the
  same initial state — µs per step and real-time factor;

and the ratios between them, the two interleaved run by run; then where the time of one
closed-loop step goes (planner, RNEA, ID, PD, DART). An untimed warm-up run first loads the
compiled (numba) kernels.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from dynarm_cli.log.records import StepRecord
from dynarm_cli.pipeline.build import (
    build_trajectory,
    initial_posture,
    load_robot,
    planner_settings,
)
from dynarm_cli.pipeline.simulate import run_simulation
from dynarm_cli.planning.joint_planner import JointPlanner
from dynarm_cli.scenario import Scenario, load_scenario
from dynarm_cli.sim.dart_sim import DartArm

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import emit

ROOT = Path(__file__).resolve().parents[1]
TASKS = ("fig5_case_C", "fig8_figure_eight")


def _discard(_record: StepRecord) -> None:
    """A sink that keeps nothing."""


def _initial_state(s: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """The simulation's initial state: the planned state at t = 0."""
    robot = load_robot(s)
    planner = JointPlanner(robot, planner_settings(s, robot), initial_posture(s, robot))
    jr = planner.step(build_trajectory(s).sample(0.0), 0.0)
    return jr.q_des, jr.qd_des


#: The parts of a closed-loop step timed by :func:`breakdown` (object, method, label).
PARTS = (
    ("targets", "ClosedLoopPlanner.cycle", "planner per cycle (FK, J, J̇q̇, J⁺v, eq. 7/8, B)"),
    ("pinocchio", "rnea", "RNEA"),
    ("id_qp", "TorqueThrustID.solve", "ID (integrated)"),
    ("controllers", "JointTorqueController.command", "joint PD + saturation"),
    ("dart", "DartArm.state", "DART state read"),
    ("dart", "DartArm.apply", "DART apply (τ, rotor wrenches)"),
    ("dart", "DartArm.step", "DART step"),
)


def breakdown(s: Scenario) -> tuple[float, dict[str, float]]:
    """(µs per control step of the loop, µs per step of each part) from one instrumented run.

    Each part is wrapped in a timer (~0.2 µs of overhead per call); the rest of the loop is glue.
    """
    import pinocchio

    from dynarm_cli.control import controllers, id_qp
    from dynarm_cli.planning import targets
    from dynarm_cli.sim import dart_sim

    owners = {
        "targets": targets,
        "pinocchio": pinocchio,
        "controllers": controllers,
        "id_qp": id_qp,
        "dart": dart_sim,
    }
    spent: dict[str, float] = {}
    restore = []
    for owner, dotted, label in PARTS:
        module = owners[owner]
        holder, attr = (
            (getattr(module, dotted.split(".")[0]), dotted.split(".")[1])
            if "." in dotted
            else (module, dotted)
        )
        original = getattr(holder, attr)
        spent[label] = 0.0

        def timed(*a: object, _f=original, _label=label, **k: object) -> object:  # type: ignore[no-untyped-def]
            t0 = time.perf_counter()
            out = _f(*a, **k)
            spent[_label] += time.perf_counter() - t0
            return out

        setattr(holder, attr, timed)
        restore.append((holder, attr, original))
    try:
        out = run_simulation(s, _discard)
    finally:
        for holder, attr, original in restore:
            setattr(holder, attr, original)
    n = out.steps
    # the blocks of targets are planned inside the first cycle of each block: not the cycle's
    label = PARTS[0][2]
    spent[label] -= out.plan_time
    return out.wall_time / n * 1e6, {k: v / n * 1e6 for k, v in spent.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    print(
        f"{'task':20s} {'loop RTF':>9s} {'µs/step':>8s} {'plan µs/step':>13s} "
        f"{'RTF w/ plan':>12s} {'DART RTF':>9s} {'µs/step':>8s} {'loop/DART':>10s} "
        f"{'w/ plan/DART':>13s}"
    )
    for name in TASKS:
        s = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
        outs = []
        records: list[StepRecord] = []
        run_simulation(s, records.append)  # untimed warm-up: loads the compiled kernels
        commands = [(r.tau_applied, r.thrust_applied) for r in records]
        robot = load_robot(s)
        arm = DartArm(robot, s.sim.step_hz)
        initial = _initial_state(s)
        dart_times = []
        for _ in range(args.repeat):  # interleaved: a change of the machine's load hits both
            outs.append(run_simulation(s, _discard))
            arm.set_state(*initial)
            t0 = time.perf_counter()
            for tau, lam in commands:
                arm.apply(tau, lam)
                arm.step()
            dart_times.append((time.perf_counter() - t0) / len(commands))
        rtf_med = statistics.median(o.real_time_factor for o in outs)
        rtf_plan = statistics.median(o.real_time_factor_with_plan for o in outs)
        plan_us = statistics.median(o.plan_time / o.steps * 1e6 for o in outs)
        dart_med = statistics.median(dart_times)
        dart_rtf = 1.0 / (dart_med * s.sim.step_hz)
        print(
            f"{name:20s} {rtf_med:9.2f} {1e6 / (rtf_med * s.rate_hz):8.1f} {plan_us:13.1f} "
            f"{rtf_plan:12.2f} {dart_rtf:9.1f} {1e6 * dart_med:8.1f} {rtf_med / dart_rtf:10.3f} "
            f"{rtf_plan / dart_rtf:13.3f}"
        )
        emit(f"sim_ratio_{name}", rtf_med / dart_rtf)
        emit(f"sim_ratio_plan_{name}", rtf_plan / dart_rtf)
        emit(f"sim_rtf_{name}", rtf_med)
        emit(f"dart_rtf_{name}", dart_rtf)
    s = load_scenario(ROOT / "scenarios" / f"{TASKS[0]}.yaml")
    total, parts = breakdown(s)
    print(f"\nWhere a closed-loop step of {TASKS[0]} goes (one instrumented run), µs per step:")
    for label, us in parts.items():
        print(f"  {label:34s} {us:7.1f}")
    print(f"  {'rest of the loop (checks, glue)':34s} {total - sum(parts.values()):7.1f}")
    print(f"  {'loop total':34s} {total:7.1f}")


if __name__ == "__main__":
    main()
