"""ID-step benchmark (issue: performance): dynarm's ID vs the authors' formulation, side by side.

Run: ``python benchmarks/bench_id.py [--repeat N]``. For both robots (dynarm3: 12 joints / 3
rotors; dynarm4x2: 16 / 8) on the planned states of a real task (Fig. 5/6 swing-up, case C / the
dynarm4x2 swing), per control step, prints median and p95 [µs] of

* ``terms``: Pinocchio RNEA + all rotor Jacobians → B(q) (dynarm's ``compute_dynamics_terms``);
* ``dynarm <solver>/<form>``: terms + :class:`TorqueThrustID` ``solve`` (online, one step at a
  time: unconstrained shortcut, daqp's own API for the reduced form, qpsolvers otherwise);
* ``dynarm daqp/reduced, QP``: the same with the shortcut off, so daqp runs every step (the cost
  of a step where a limit binds);
* ``authors (OSQP)``: terms + the authors' formulation as their C++ code runs it — the full QP
  over [τ; λ] with box rows plus the RNEA equality rows, OSQP through its own API, set up once and
  only updated each step (B values, bounds), warm start on, polish off, eps_abs = eps_rel = 1e-8,
  max_iter 1000;

the ratio of each to the authors' time, and max |Δλ| [N] against an exact reference (daqp through
qpsolvers, no shortcut). The methods are interleaved (each runs once per state in turn), so the
ratios are side by side even when the machine's load changes during the run. A second table times planning: the whole 1 s task (IK + references +
batched ID) and the ID amortised per step.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
import osqp
import scipy.sparse as sp

from dynarm_cli.control.id_qp import TorqueThrustID
from dynarm_cli.control.solvers import installed_solvers
from dynarm_cli.log.records import StepRecord
from dynarm_cli.model.dynamics import DynamicsTerms, compute_dynamics_terms
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.pipeline.build import id_limits, id_weights, load_robot
from dynarm_cli.pipeline.plan import run_plan
from dynarm_cli.scenario import Scenario, load_scenario

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import emit

ROOT = Path(__file__).resolve().parents[1]
TASKS = {"dynarm3": "fig5_case_C", "dynarm4x2": "dynarm4x2_swing"}
#: The authors' formulation per step on dynarm3 as the issue's prototype measured it [µs]: the
#: yardstick that turns this run's times into that machine's when the load changes its speed.
PROTOTYPE_AUTHORS_US = 69.0


class AuthorsOSQP:
    """The authors' full QP in OSQP, set up once; :meth:`solve` only updates values."""

    def __init__(self, robot: RobotModel, s: Scenario) -> None:
        w, lim = id_weights(s, robot), id_limits(s, robot)
        nq, nr = robot.nq, robot.nr
        n = nq + nr
        self.nq, self.nr = nq, nr
        P = sp.diags(2.0 * np.concatenate([w.torque, w.thrust])).tocsc()
        # A = [I_n (box rows); [I_nq  B] (equality rows)], B dense: build CSC by hand so the
        # positions of B's values in A.data are known.
        data, indices, indptr = [], [], [0]
        self.b_pos = np.empty((nq, nr), dtype=np.intp)
        for j in range(nq):  # τ_j columns: box row j, equality row n + j
            data += [1.0, 1.0]
            indices += [j, n + j]
            indptr.append(len(data))
        for i in range(nr):  # λ_i columns: box row nq + i, equality rows n .. n + nq - 1
            data.append(1.0)
            indices.append(nq + i)
            for j in range(nq):
                self.b_pos[j, i] = len(data)
                data.append(1.0)
                indices.append(n + j)
            indptr.append(len(data))
        A = sp.csc_matrix((np.array(data), np.array(indices), np.array(indptr)), shape=(n + nq, n))
        self.Ax = A.data.copy()
        self.lower = np.concatenate([lim.tau_min, lim.thrust_min, np.zeros(nq)])
        self.upper = np.concatenate([lim.tau_max, lim.thrust_max, np.zeros(nq)])
        self.solver = osqp.OSQP()
        self.solver.setup(
            P,
            np.zeros(n),
            A,
            self.lower,
            self.upper,
            warm_starting=True,
            polishing=False,
            eps_abs=1e-8,
            eps_rel=1e-8,
            max_iter=1000,
            verbose=False,
        )

    def solve(self, terms: DynamicsTerms) -> np.ndarray:
        """λ [N] for one step."""
        self.Ax[self.b_pos] = terms.thrust_map
        self.lower[-self.nq :] = terms.rnea
        self.upper[-self.nq :] = terms.rnea
        self.solver.update(Ax=self.Ax, l=self.lower, u=self.upper)
        res = self.solver.solve()
        return np.asarray(res.x[self.nq :])


def _states(s: Scenario) -> list[StepRecord]:
    recs: list[StepRecord] = []
    run_plan(s, recs.append)
    return recs


def _discard(_value: object) -> None:
    """Drop a result (the terms-only row has no λ)."""


def _time_interleaved(
    methods: list[tuple[str, Callable[[StepRecord], np.ndarray | None]]],
    states: list[StepRecord],
    repeat: int,
) -> list[tuple[str, list[float], list[np.ndarray]]]:
    """Per-step wall times and λ of every method, interleaved: at each state every method runs
    once, so a busy phase of the machine hits all methods alike (side-by-side ratios)."""
    times: list[list[float]] = [[] for _ in methods]
    lams: list[list[np.ndarray]] = [[] for _ in methods]
    for r in range(repeat):
        for rec in states:
            for m, (_, fn) in enumerate(methods):
                t0 = time.perf_counter()
                lam = fn(rec)
                times[m].append(time.perf_counter() - t0)
                if r == 0 and lam is not None:
                    lams[m].append(lam)
    return [(name, times[m], lams[m]) for m, (name, _) in enumerate(methods)]


def _fmt(samples: list[float]) -> tuple[float, float]:
    us = np.array(samples) * 1e6
    return float(np.median(us)), float(np.percentile(us, 95))


def bench_id(repeat: int) -> None:
    print("ID step, per control step [µs] (median, p95); ratio = authors' median / this median;")
    print(
        f"norm. = the median on the issue's prototype machine (dynarm3: scaled so that the "
        f"authors' step is {PROTOTYPE_AUTHORS_US:.0f} µs)"
    )
    print(
        f"{'robot':10s} {'method':26s} {'median':>8s} {'p95':>8s} {'ratio':>7s} {'max|Δλ| [N]':>12s}"
        f" {'norm.':>8s}"
    )
    for robot_name, task in TASKS.items():
        s = load_scenario(ROOT / "scenarios" / f"{task}.yaml")
        robot = load_robot(s)
        states = _states(s)
        data = robot.model.createData()
        w, lim = id_weights(s, robot), id_limits(s, robot)

        def terms_of(
            rec: StepRecord, robot: RobotModel = robot, data: object = data
        ) -> DynamicsTerms:
            return compute_dynamics_terms(robot, data, rec.q, rec.qd, rec.qdd)

        exact = TorqueThrustID(
            robot, w, lim, "reduced", "daqp", skip_qp_when_inactive=False, direct_api=False
        )
        ref = [exact.solve(terms_of(rec)).thrust for rec in states]
        authors = AuthorsOSQP(robot, s)
        methods: list[tuple[str, Callable[[StepRecord], np.ndarray | None]]] = [
            ("authors (OSQP, full)", lambda rec, a=authors: a.solve(terms_of(rec))),
            ("terms only (Pinocchio)", lambda rec: _discard(terms_of(rec))),
        ]
        for solver in installed_solvers():
            for form in ("reduced", "full"):
                ident = TorqueThrustID(robot, w, lim, form, solver)  # type: ignore[arg-type]
                methods.append(
                    (f"dynarm {solver}/{form}", lambda rec, i=ident: i.solve(terms_of(rec)).thrust)
                )
        # The QP path itself, as when a limit binds: daqp's own API on the reduced form, no shortcut.
        forced = TorqueThrustID(robot, w, lim, "reduced", "daqp", skip_qp_when_inactive=False)
        methods.append(
            ("dynarm daqp/reduced, QP", lambda rec, i=forced: i.solve(terms_of(rec)).thrust)
        )
        rows = _time_interleaved(methods, states, repeat)
        t_auth = rows[0][1]
        auth_med = _fmt(t_auth)[0]
        # dynarm3's times on the prototype machine: scaled by its authors' step (69 µs)
        scale = PROTOTYPE_AUTHORS_US / auth_med if robot_name == "dynarm3" else float("nan")
        for name, t, lam in rows:
            med, p95 = _fmt(t)
            dl = (
                max(float(np.abs(a - b).max()) for a, b in zip(lam, ref, strict=True))
                if lam
                else float("nan")
            )
            print(
                f"{robot_name:10s} {name:26s} {med:8.1f} {p95:8.1f} {auth_med / med:7.2f} "
                f"{dl:12.2e} {med * scale:8.1f}"
            )
            if name == "dynarm daqp/reduced":
                emit(f"id_ratio_{robot_name}", auth_med / med)
                emit(f"id_us_{robot_name}", med)


def bench_plan(repeat: int) -> None:
    print("\nPlanning the 1 s Fig. 5 task at 1 kHz (1001 steps), daqp reduced, no log I/O")
    s = load_scenario(ROOT / "scenarios" / "fig5_case_C.yaml")
    robot = load_robot(s)
    data = robot.model.createData()
    states = _states(s)
    authors = AuthorsOSQP(robot, s)
    totals: list[float] = []
    id_amortised: list[float] = []
    authors_medians: list[float] = []
    for _ in range(max(repeat, 5)):
        # The authors' ID over the same 1001 states, right before each plan: a yardstick measured
        # in the same phase of the machine's load (per-step median, as in the ID table).
        steps = []
        for rec in states:
            t0 = time.perf_counter()
            authors.solve(compute_dynamics_terms(robot, data, rec.q, rec.qd, rec.qdd))
            steps.append(time.perf_counter() - t0)
        authors_medians.append(statistics.median(steps))
        recs: list[StepRecord] = []
        t0 = time.perf_counter()
        run_plan(s, recs.append)
        totals.append(time.perf_counter() - t0)
        id_amortised.append(statistics.fmean(r.solve_time for r in recs))
    print(
        f"  end to end: median {1e3 * statistics.median(totals):.1f} ms, "
        f"fastest {1e3 * min(totals):.1f} ms ({len(totals)} runs)"
    )
    print(f"  ID amortised per step: {1e6 * statistics.median(id_amortised):.2f} µs")
    print(
        "  the authors' ID step (terms + OSQP), median over the same 1001 states, timed before "
        f"each plan: {1e6 * statistics.median(authors_medians):.1f} µs "
        f"(fastest pass {1e6 * min(authors_medians):.1f} µs)"
    )
    # The load changes the machine's speed within seconds; the fastest runs of both are the
    # least disturbed ones, so their ratio is the steadiest yardstick.
    print(
        "  fastest plan on the issue's prototype machine (scaled so that the authors' fastest "
        f"step is {PROTOTYPE_AUTHORS_US:.0f} µs): "
        f"{1e3 * min(totals) * PROTOTYPE_AUTHORS_US * 1e-6 / min(authors_medians):.1f} ms"
    )


def bench_cli_startup(repeat: int) -> None:
    import subprocess
    import sys

    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "dynarm_cli.cli", "--help"], capture_output=True, check=True
        )
        times.append(time.perf_counter() - t0)
    print(f"\n`dynarm --help`: {1e3 * statistics.median(times):.0f} ms (median of {repeat})")
    emit("help_ms", 1e3 * statistics.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    bench_id(args.repeat)
    bench_plan(args.repeat)
    bench_cli_startup(max(args.repeat, 5))


if __name__ == "__main__":
    main()
