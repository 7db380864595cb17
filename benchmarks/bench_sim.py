"""Simulation benchmark: closed-loop real-time factor at 1 kHz and DART stepping alone.

Run: ``python benchmarks/bench_sim.py [--repeat N]``. For the Fig. 5 min-jerk and the Fig. 8/9
figure-eight tasks, prints the median over N runs of

* closed loop: controller (IK + references + ID) + DART, no log I/O — real-time factor;
* DART alone: ``apply`` + ``world.step`` replaying the closed loop's applied commands from the
  same initial state — µs per step and real-time factor;

and the ratio between them (the controller's share of a step), then where the time of one
closed-loop step goes (planner, dynamics terms, ID, PD, DART). An untimed warm-up run first
loads the compiled (numba) kernels.
"""

from __future__ import annotations

import argparse
import statistics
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
    ("planner", "JointPlanner.step", "joint planner (IK, J⁺, eq. 7/8)"),
    ("simulate", "compute_dynamics_terms", "dynamics terms (RNEA, B)"),
    ("controllers", "FeedforwardPolicy.compute", "ID (integrated)"),
    ("controllers", "JointTorqueController.command", "joint PD + saturation"),
    ("dart", "DartArm.state", "DART state read"),
    ("dart", "DartArm.apply", "DART apply (τ, rotor wrenches)"),
    ("dart", "DartArm.step", "DART step"),
)


def breakdown(s: Scenario) -> tuple[float, dict[str, float]]:
    """(µs per control step of the loop, µs per step of each part) from one instrumented run.

    Each part is wrapped in a timer (~0.2 µs of overhead per call); the rest of the loop is glue.
    """
    from dynarm_cli.control import controllers
    from dynarm_cli.pipeline import simulate
    from dynarm_cli.planning import joint_planner
    from dynarm_cli.sim import dart_sim

    owners = {
        "planner": joint_planner,
        "simulate": simulate,
        "controllers": controllers,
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
    return out.wall_time / n * 1e6, {k: v / n * 1e6 for k, v in spent.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    print(f"{'task':20s} {'closed-loop RTF':>16s} {'µs/step':>9s} {'DART RTF':>9s} {'µs/step':>9s}")
    for name in TASKS:
        s = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
        rtf: list[float] = []
        records: list[StepRecord] = []
        run_simulation(s, _discard)  # untimed warm-up: loads the compiled kernels
        for i in range(args.repeat):
            sink = records.append if i == 0 else _discard
            rtf.append(run_simulation(s, sink).real_time_factor)
        commands = [(r.tau_applied, r.thrust_applied) for r in records]
        robot = load_robot(s)
        arm = DartArm(robot, s.sim.step_hz)
        dart_times = []
        for _ in range(args.repeat):
            arm.set_state(*_initial_state(s))
            t0 = time.perf_counter()
            for tau, lam in commands:
                arm.apply(tau, lam)
                arm.step()
            dart_times.append((time.perf_counter() - t0) / len(commands))
        rtf_med = statistics.median(rtf)
        dart_med = statistics.median(dart_times)
        print(
            f"{name:20s} {rtf_med:16.2f} {1e6 / (rtf_med * s.rate_hz):9.1f} "
            f"{1.0 / (dart_med * s.sim.step_hz):9.1f} {1e6 * dart_med:9.1f}"
        )
    s = load_scenario(ROOT / "scenarios" / f"{TASKS[0]}.yaml")
    total, parts = breakdown(s)
    print(f"\nWhere a closed-loop step of {TASKS[0]} goes (one instrumented run), µs per step:")
    for label, us in parts.items():
        print(f"  {label:34s} {us:7.1f}")
    print(f"  {'rest of the loop (checks, glue)':34s} {total - sum(parts.values()):7.1f}")
    print(f"  {'loop total':34s} {total:7.1f}")


if __name__ == "__main__":
    main()
