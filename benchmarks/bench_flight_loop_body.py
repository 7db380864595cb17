"""The flight loop's own per-cycle work, alone (issue #15, "Speed").

Run: ``python benchmarks/bench_flight_loop_body.py [--repeat N]``. One run of each scenario
records what the controller (``FlightController.step``), the terms (``FlightModel.compute``) and
DART (``DartFlyer.state``) return; then :func:`run_flight_simulation` is replayed ``N`` times
with those three answering from the recording, DART's ``apply`` / ``step`` doing nothing and a
sink that keeps nothing. The replay's ``wall_time`` per cycle is the loop body of
``run_flight_simulation`` itself (the state check, the references, the derived arrays, the
record, the worst errors, the progress callback) plus ~1 µs of the replaying stand-ins; for the
multirotor baseline it includes the baseline's step and DART's ``set_joint_servos``. The
"+ bar" column passes the CLI's progress bar (``dynarm simulate``'s, rich; disabled off a
terminal, but updated).

The loop of another tree runs the same way: ``PYTHONPATH=<tree> python
benchmarks/bench_flight_loop_body.py`` (only public names are used); alternate the trees' runs.
"""

from __future__ import annotations

import argparse
import copy
import os
import statistics
import sys
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_flight_loop import scenarios

from dynarm_cli.control.flight_controller import FlightController
from dynarm_cli.model.floating import FlightModel
from dynarm_cli.pipeline.flight_sim import run_flight_simulation
from dynarm_cli.scenario import Scenario
from dynarm_cli.scenario.edit import with_edits
from dynarm_cli.sim.dart_flyer import DartFlyer

#: (class, method) answered from the recording; (class, method) made to do nothing.
REPLAYED = ((DartFlyer, "state"), (FlightModel, "compute"), (FlightController, "step"))
SILENCED = ((DartFlyer, "apply"), (DartFlyer, "step"))
#: Every realism option on the swing (noise on the state and the thrust, rotor lag).
REALISM = {
    "sim.sensor_noise.q": 1e-3,
    "sim.sensor_noise.base_attitude": 1e-3,
    "sim.rotor_time_constant": 0.02,
    "sim.thrust_noise": 0.1,
}


def _record(s: Scenario) -> dict[str, list[Any]]:
    """What the replayed methods return in one run of ``s``, in call order (copies)."""
    tapes: dict[str, list[Any]] = {name: [] for _, name in REPLAYED}
    originals = [(cls, name, cls.__dict__[name]) for cls, name in REPLAYED]
    for cls, name, original in originals:

        def keep(*a: Any, _f: Callable[..., Any] = original, _n: str = name, **k: Any) -> Any:
            out = _f(*a, **k)
            tapes[_n].append(copy.deepcopy(out))
            return out

        setattr(cls, name, keep)
    try:
        run_flight_simulation(s, lambda _r: None)
    finally:
        for cls, name, original in originals:
            setattr(cls, name, original)
    return tapes


def _replay(s: Scenario, tapes: dict[str, list[Any]], progress: Any = None) -> float:
    """µs per cycle of one replayed run."""
    originals = [(cls, name, cls.__dict__[name]) for cls, name in REPLAYED + SILENCED]
    answers: dict[str, Iterator[Any]] = {name: iter(tape) for name, tape in tapes.items()}
    for cls, name in REPLAYED:
        setattr(cls, name, lambda *_a, _i=answers[name], **_k: next(_i))
    for cls, name in SILENCED:
        setattr(cls, name, lambda *_a, **_k: None)
    try:
        out = run_flight_simulation(s, lambda _r: None, progress)
    finally:
        for cls, name, original in originals:
            setattr(cls, name, original)
    return out.wall_time / out.steps * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    import dynarm_cli
    from dynarm_cli.cli.app import _progress

    runs = scenarios(1.0)
    chosen = {name: runs[name] for name in ("hover daqp", "swing daqp", "swing multirotor")}
    chosen["swing daqp realism"] = with_edits(runs["swing daqp"], REALISM, label="")
    bar = _progress("simulate")
    with bar:
        task = bar.add_task("bench")

        def update(k: int, n: int) -> None:
            bar.update(task, completed=k, total=n)

        print(f"(tree {Path(dynarm_cli.__file__).parents[1]}; median of {args.repeat} replays)")
        print(f"{'loop body':22s} {'µs/cycle':>9s} {'+ bar':>7s}")
        for name, s in chosen.items():
            tapes = _record(s)
            plain, with_bar = [], []
            for _ in range(args.repeat):
                plain.append(_replay(s, tapes))
                with_bar.append(_replay(s, tapes, update))
            print(f"{name:22s} {statistics.median(plain):9.2f} {statistics.median(with_bar):7.2f}")
    print(f"(load {os.getloadavg()[0]:.2f})")


if __name__ == "__main__":
    main()
