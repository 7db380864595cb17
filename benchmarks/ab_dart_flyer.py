"""A/B of ``DartFlyer``'s per-step calls: a "before" ``sim/dart_flyer.py`` against this tree's, in
one process, interleaved run by run (issue #15; docs/performance.md §3b, "DART state read and
apply").

Run from the tree to measure (``PYTHONPATH`` set to it):
``python benchmarks/ab_dart_flyer.py --before /path/to/old/dynarm_cli/sim/dart_flyer.py
[--scenario "hover daqp"] [--repeat N]``. Prints, per variant, the per-call medians [µs] of
``state``, ``apply``, ``step`` and ``set_joint_servos``:

* **replay** (warm): ``state`` + ``apply`` + ``step`` back to back, replaying the scenario's
  applied commands from its initial state (DART's data stays in the caches);
* **loop**: the logged closed loop of ``bench_flight_loop.py`` with each variant's class (the
  rest of the cycle between the calls, as ``dynarm simulate`` runs it), and its µs per step;

and whether the two variants read the same states (replay) and wrote the same records (loop, all
fields but the wall-clock ``solve_time``), bit for bit.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import os
import statistics
import sys
import tempfile
import time
import warnings
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_flight_loop as bfl

from dynarm_cli.model.robot import RobotModel
from dynarm_cli.pipeline.flight_sim import run_flight_simulation
from dynarm_cli.sim import dart_flyer

CALLS = ("state", "apply", "step", "set_joint_servos")


def _load(path: Path) -> ModuleType:
    spec = importlib.util.spec_from_file_location("before_dart_flyer", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _timed_class(base: type, spent: dict[str, list[int]]) -> type:
    """A subclass of ``base`` whose :data:`CALLS` append their duration [ns] to ``spent``."""
    clock = time.perf_counter_ns

    def timed(name: str) -> Any:
        call = getattr(base, name)

        def wrapper(*args: Any) -> Any:
            t0 = clock()
            out = call(*args)
            spent[name].append(clock() - t0)
            return out

        return wrapper

    return type(f"Timed{base.__name__}", (base,), {name: timed(name) for name in CALLS})


def replay(cls: type, robot: RobotModel, rate_hz: float, first: Any, commands: list[Any]) -> Any:
    """(per-call medians [µs] of state, apply, step; the states read) replaying ``commands``."""
    flyer = cls(robot, rate_hz)
    flyer.set_state(
        np.concatenate([first.base_pose, first.q_true]),
        np.concatenate([first.base_twist, first.qd_true]),
    )
    clock = time.perf_counter_ns
    times = np.empty((len(commands), 3))
    states = []
    for k, (tau, thrust) in enumerate(commands):
        t0 = clock()
        states.append(flyer.state())
        t1 = clock()
        flyer.apply(tau, thrust)
        t2 = clock()
        flyer.step()
        times[k] = (t1 - t0, t2 - t1, clock() - t2)
    return np.median(times, axis=0) / 1e3, states


def same_records(a: list[Any], b: list[Any]) -> bool:
    """Every field of every record equal bit for bit (NaN = NaN), ``solve_time`` aside."""
    for ra, rb in zip(a, b, strict=True):
        for field in dataclasses.fields(ra):
            if field.name == "solve_time":
                continue
            x, y = getattr(ra, field.name), getattr(rb, field.name)
            if isinstance(x, np.ndarray):
                if not np.array_equal(x, y, equal_nan=True):
                    return False
            elif x != y and not (x != x and y != y):
                return False
    return True


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--before", type=Path, required=True, help="the old sim/dart_flyer.py")
    parser.add_argument("--scenario", default="hover daqp", help="a bench_flight_loop scenario")
    parser.add_argument("--repeat", type=int, default=4)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    s = bfl.scenarios(2.0)[args.scenario]
    variants = {"before": _load(args.before).DartFlyer, "after": dart_flyer.DartFlyer}
    records: dict[str, list[Any]] = {}
    for name, cls in variants.items():  # warm-up (compiled kernels) and the records compared
        saved = dart_flyer.DartFlyer
        dart_flyer.DartFlyer = cls
        try:
            records[name] = []
            run_flight_simulation(s, records[name].append)
        finally:
            dart_flyer.DartFlyer = saved
    recs = records["before"]
    commands = [(r.tau_applied, r.thrust_applied) for r in recs]
    robot = RobotModel.from_file(s.robot_file)
    warm: dict[str, list[Any]] = {k: [] for k in variants}
    loop: dict[str, list[list[float]]] = {k: [] for k in variants}
    states: dict[str, list[Any]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.repeat):
            order = list(variants) if r % 2 == 0 else list(variants)[::-1]
            for name in order:
                medians, states[name] = replay(variants[name], robot, s.rate_hz, recs[0], commands)
                warm[name].append(medians)
                spent: dict[str, list[int]] = {c: [] for c in CALLS}
                saved = dart_flyer.DartFlyer
                dart_flyer.DartFlyer = _timed_class(variants[name], spent)
                try:
                    out = bfl.logged_run(s, Path(tmp))
                finally:
                    dart_flyer.DartFlyer = saved
                row = [statistics.median(spent[c]) / 1e3 if spent[c] else 0.0 for c in CALLS]
                loop[name].append([*row, out.wall_time / out.steps * 1e6])
    load = os.getloadavg()[0]
    same_states = all(
        np.array_equal(qa, qb) and np.array_equal(va, vb)
        for (qa, va), (qb, vb) in zip(states["before"], states["after"], strict=True)
    )
    print(
        f"{args.scenario}: {len(commands)} steps, {args.repeat} interleaved runs per variant, "
        f"load {load:.2f}; medians [µs]"
    )
    print(
        f"  same states (replay): {same_states}; "
        f"same records (loop): {same_records(records['before'], records['after'])}"
    )
    for name in variants:
        w = np.median(np.array(warm[name]), axis=0)
        m = np.median(np.array(loop[name]), axis=0)
        print(
            f"  {name:6s} replay: state {w[0]:5.2f} apply {w[1]:5.2f} step {w[2]:5.2f} | "
            f"loop: state {m[0]:5.2f} apply {m[1]:5.2f} step {m[2]:5.2f} "
            f"servos {m[3]:5.2f}, {m[4]:6.1f} µs/step"
        )


if __name__ == "__main__":
    main()
