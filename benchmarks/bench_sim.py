"""Simulation benchmark: closed-loop real-time factor at 1 kHz and DART stepping alone.

Run: ``python benchmarks/bench_sim.py [--repeat N]``. For the Fig. 5 min-jerk and the Fig. 8/9
figure-eight tasks, prints the median over N runs of

* closed loop: controller (IK + references + ID) + DART, no log I/O — real-time factor;
* DART alone: ``apply`` + ``world.step`` replaying the closed loop's applied commands from the
  same initial state — µs per step and real-time factor;

and the ratio between them (the controller's share of a step). An untimed warm-up run first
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


if __name__ == "__main__":
    main()
