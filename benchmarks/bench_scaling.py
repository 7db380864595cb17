"""Scaling benchmark: ID step, plan and closed-loop step against the robot's size.

Run: ``python benchmarks/bench_scaling.py [--repeat N] [--links 3,4,6,8] [--plot PATH]``.

The robots are generated with ``robots/generate.py``'s dynarm3 parameters and ``n_links``
links (one 2-DoF-gimballed rotor per link: 2n skeleton + 2n vectoring joints, n rotors), the
skeleton joints' torque limits scaled by max(1, n/3) so that the longer arms can do the task. The
task is the Fig. 5 swing-up (1.3 m up in 1 s, minimum jerk, 1 kHz, case C weights,
``id.on_infeasible: least_violation``) as far out along each arm's reach as on dynarm3. Figures,
medians over N runs:

- ``ID step``: as ``bench_id.py`` times it, the dynamics terms (RNEA, B) and the online ID
  (:meth:`TorqueThrustID.solve`, daqp, reduced form) at every planned state, µs per step (the unconstrained shortcut where no limit binds, the QP where one does);
- ``plan``: ``run_plan`` end to end, no log I/O [ms] and µs per step;
- ``closed loop``: ``run_simulation``'s loop (controller + DART) µs per step, and the targets
  planned ahead of it µs per step.

``--plot`` writes the figures against the link count as a PNG.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import statistics
import sys
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any

import yaml

from dynarm_cli.log.records import StepRecord
from dynarm_cli.model.dynamics import compute_dynamics_terms
from dynarm_cli.pipeline.build import build_id, load_robot
from dynarm_cli.pipeline.plan import run_plan
from dynarm_cli.pipeline.simulate import run_simulation
from dynarm_cli.scenario import Scenario, parse_scenario

ROOT = Path(__file__).resolve().parents[1]


def _generator() -> Any:
    spec = importlib.util.spec_from_file_location("robot_generate", ROOT / "robots" / "generate.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["robot_generate"] = module
    spec.loader.exec_module(module)
    return module


def _scenario(directory: Path, n_links: int) -> Scenario:
    """The scaled Fig. 5 task on a generated ``n_links`` robot written under ``directory``."""
    gen = _generator()
    base = gen.DYNARM3
    scale = max(1.0, n_links / 3.0)  # a longer arm needs stronger joints for the same task

    def stronger(lim: Any) -> Any:
        return dataclasses.replace(lim, rated=lim.rated * scale, peak=lim.peak * scale)

    params = dataclasses.replace(
        base,
        name=f"gen{n_links}",
        n_links=n_links,
        root_limits=tuple(stronger(x) for x in base.root_limits),
        link_limits=tuple(stronger(x) for x in base.link_limits),
    )
    urdf, robot_yaml = gen.build(params)
    folder = directory / params.name
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{params.name}.urdf").write_text(urdf)
    (folder / "robot.yaml").write_text(robot_yaml)
    reach = n_links * (params.module_length + params.link_length)
    posture = {"joint1_pitch": 1.19, "joint2_pitch": -1.19}
    data = yaml.safe_load((ROOT / "scenarios" / "fig5_case_C.yaml").read_text())
    data.update(name=f"scaling_{n_links}", robot=str(folder / "robot.yaml"))
    # fig5: start [1.5, 0, -0.5], goal [1.5, 0, 0.8] m for a 1.9 m reach: the same 1.3 m
    # swing-up in 1 s, as far out along the reach
    x = 1.5 / 1.9 * reach
    data["task"].update(start=[x, 0.0, -0.5], goal=[x, 0.0, 0.8])
    data["planner"]["initial_posture"] = posture
    data["id"]["on_infeasible"] = "least_violation"
    data.setdefault("sim", {})["max_ee_error"] = 10.0
    return parse_scenario(data, source=f"scaling_{n_links}.yaml", base_dir=directory)


def _id_step_us(s: Scenario, records: list[StepRecord]) -> float:
    robot = load_robot(s)
    ident = build_id(s, robot)
    data = robot.model.createData()
    times = []
    for r in records:
        t0 = time.perf_counter()
        ident.solve(compute_dynamics_terms(robot, data, r.q, r.qd, r.qdd))
        times.append(time.perf_counter() - t0)
    return 1e6 * statistics.median(times)


def measure(s: Scenario, repeat: int) -> dict[str, float]:
    """Medians of the figures of one robot (module docstring)."""
    records: list[StepRecord] = []
    run_plan(s, records.append)  # warm-up, and the states of the ID step
    run_simulation(s, lambda _r: None)
    plans, ids, loops, aheads = [], [], [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        run_plan(s, lambda _r: None)
        plans.append(time.perf_counter() - t0)
        ids.append(_id_step_us(s, records))
        out = run_simulation(s, lambda _r: None)
        loops.append(out.wall_time / out.steps * 1e6)
        aheads.append(out.plan_time / out.steps * 1e6)
    n = len(records)
    robot = load_robot(s)
    return {
        "nq": robot.nq,
        "nr": robot.nr,
        "id_us": statistics.median(ids),
        "plan_ms": 1e3 * statistics.median(plans),
        "plan_us": 1e6 * statistics.median(plans) / n,
        "loop_us": statistics.median(loops),
        "ahead_us": statistics.median(aheads),
    }


def plot(rows: dict[int, dict[str, float]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    links = sorted(rows)
    fig, ax = plt.subplots(figsize=(6.0, 3.6), layout="constrained")
    for key, label in (
        ("id_us", "ID step"),
        ("plan_us", "plan, per step"),
        ("ahead_us", "closed loop: targets planned ahead, per step"),
        ("loop_us", "closed-loop step (controller + DART)"),
    ):
        ax.plot(links, [rows[n][key] for n in links], "o-", label=label)
    ax.set_xlabel("links (2 skeleton + 2 gimbal joints and 1 rotor each)")
    ax.set_ylabel("µs per control step")
    ax.set_xticks(links)
    ax.set_ylim(bottom=0.0)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--links", default="3,4,6,8")
    parser.add_argument("--plot", type=Path, default=None)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    links = [int(v) for v in args.links.split(",")]
    rows: dict[int, dict[str, float]] = {}
    print(
        f"{'links':>5s} {'Nq':>3s} {'Nr':>3s} {'ID step [µs]':>13s} {'plan [ms]':>10s} "
        f"{'plan [µs/step]':>15s} {'loop [µs/step]':>15s} {'ahead [µs/step]':>16s}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        for n in links:
            r = rows[n] = measure(_scenario(Path(tmp), n), args.repeat)
            print(
                f"{n:5d} {int(r['nq']):3d} {int(r['nr']):3d} {r['id_us']:13.1f} "
                f"{r['plan_ms']:10.1f} {r['plan_us']:15.1f} {r['loop_us']:15.1f} "
                f"{r['ahead_us']:16.1f}"
            )
            sys.stdout.flush()
    base = rows[links[0]]
    print(f"\nrelative to {links[0]} links:")
    for n in links:
        r = rows[n]
        ratios = [r[k] / base[k] for k in ("id_us", "plan_us", "loop_us", "ahead_us")]
        print(
            f"{n:5d} links: "
            + "  ".join(f"{v:5.2f}x" for v in ratios)
            + "  (ID, plan, loop, ahead)"
        )
    if args.plot is not None:
        plot(rows, args.plot)
        print(f"plot: {args.plot}")


if __name__ == "__main__":
    main()
