"""Sweeps (``dynarm sweep``; ``dynarm tune`` is in tests/test_tune.py).

Expansion and schema errors run without executing points. The run tests use the shipped 8-point
``scenarios/sweeps/ci_sweep.yaml`` (the Fig. 5 task at 200 Hz, ~0.3 s per point) or small variants,
locally with 2 workers and on a Dask ``LocalCluster(n_workers=2, processes=True)``.
Fault injection: :func:`crash_once` / :func:`crash_always` are point functions (importable by the
spawned workers as ``tests.test_sweep``) that kill their worker process with ``os._exit``.
"""

from __future__ import annotations

import json
import os
import textwrap
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from dynarm_cli.errors import DynarmError
from dynarm_cli.sweep import (
    DaskEngine,
    LocalEngine,
    PointResult,
    PointTask,
    SweepEngineError,
    SweepError,
    SweepProgress,
    expand_points,
    load_sweep,
    make_engine,
    run_point,
    run_sweep,
)
from dynarm_cli.sweep.points import expand_values, point_id, set_dotted
from dynarm_cli.sweep.report import pareto_front
from dynarm_cli.sweep.table import flatten, is_timing_column, read_table_csv
from tests.conftest import ROOT

SCENARIOS = ROOT / "scenarios"
CI_SWEEP = SCENARIOS / "sweeps" / "ci_sweep.yaml"
FIG5 = SCENARIOS / "fig5_case_C.yaml"


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------


def write_sweep(tmp_path: Path, body: str, name: str = "sweep.yaml") -> Path:
    """A sweep file in ``tmp_path`` whose base is the Fig. 5 case C scenario."""
    path = tmp_path / name
    path.write_text(f"base: {FIG5}\n" + textwrap.dedent(body), encoding="utf-8")
    return path


def temp_files(root: Path) -> list[Path]:
    """Every leftover temporary file of ``atomic_write`` under ``root``."""
    found = []
    for dirpath, _dirs, files in os.walk(root):
        found += [Path(dirpath) / f for f in files if f.endswith(".tmp")]
    return found


def crash_once(task: PointTask) -> PointResult:
    """Kill the worker the first time point 3 runs, halfway through writing its summary.

    The marker file makes the retry run normally; the dead writer leaves its temporary file.
    """
    from dynarm_cli.log.atomic import atomic_write

    marker = Path(task.out_dir) / f"crashed-{task.point_id}"
    if task.index == 3 and not marker.exists():
        marker.write_text("crashed\n")
        task.point_dir.mkdir(parents=True, exist_ok=True)
        with atomic_write(task.point_dir / "summary.json") as tmp:
            tmp.write_text('{"truncated')
            os._exit(1)
    return run_point(task)


def crash_always(task: PointTask) -> PointResult:
    """Kill the worker process every time point 1 runs (counted in a file)."""
    if task.index == 1:
        counter = Path(task.out_dir) / "crash-count"
        with open(counter, "a") as f:
            f.write("x")
        os._exit(1)
    return run_point(task)


@pytest.fixture(scope="module")
def dask_cluster() -> Iterator[Any]:
    """A 2-process Dask LocalCluster shared by the Dask tests."""
    import logging

    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",
        silence_logs=logging.ERROR,
    ) as cluster:
        yield cluster


# --------------------------------------------------------------------------------------------
# expansion
# --------------------------------------------------------------------------------------------


def test_grid_product_order_and_stable_ids(tmp_path: Path) -> None:
    path = write_sweep(
        tmp_path,
        """
        axes:
          id.weights.thrust: {logspace: {start: 0.01, stop: 10, num: 4}}
          planner.acceleration: {grid: [pinv, consistent]}
        """,
    )
    points = expand_points(load_sweep(path))
    assert [p.values for p in points] == [
        {"id.weights.thrust": w, "planner.acceleration": a}
        for w in (0.01, 0.1, 1.0, 10.0)
        for a in ("pinv", "consistent")
    ]
    assert [p.index for p in points] == list(range(8))
    assert len({p.point_id for p in points}) == 8
    assert [p.w2 for p in points] == [0.01, 0.01, 0.1, 0.1, 1.0, 1.0, 10.0, 10.0]
    assert all(p.w1 == 1.0 for p in points)
    assert points[0].spec["id"]["weights"]["thrust"] == 0.01
    # The id depends on the values only: swapping the axes in the file keeps every id.
    swapped = write_sweep(
        tmp_path,
        """
        axes:
          planner.acceleration: {grid: [pinv, consistent]}
          id.weights.thrust: {logspace: {start: 0.01, stop: 10, num: 4}}
        """,
        name="swapped.yaml",
    )
    other = expand_points(load_sweep(swapped), deep_check=False)
    assert {p.point_id for p in other} == {p.point_id for p in points}
    assert other[0].values == {"planner.acceleration": "pinv", "id.weights.thrust": 0.01}


def test_point_id_canonical() -> None:
    assert point_id({"a": 1, "b": "x"}) == point_id({"b": "x", "a": 1.0})
    assert point_id({"a": 1}) != point_id({"a": 2})
    assert len(point_id({"a": [1, 2]})) == 12


def test_zip_with_grid_axis(tmp_path: Path) -> None:
    path = write_sweep(
        tmp_path,
        """
        combine: zip
        axes:
          task.duration: [1.0, 1.5]
          id.weights.thrust: {linspace: {start: 0.1, stop: 0.3, num: 2}}
          planner.acceleration: {grid: [pinv, consistent]}
        """,
    )
    values = expand_values(load_sweep(path))
    assert values == [
        {"task.duration": d, "id.weights.thrust": w, "planner.acceleration": a}
        for d, w in ((1.0, 0.1), (1.5, 0.3))
        for a in ("pinv", "consistent")
    ]


def test_linspace_logspace_values(tmp_path: Path) -> None:
    path = write_sweep(
        tmp_path,
        """
        axes:
          task.duration: {linspace: {start: 1.0, stop: 2.0, num: 5}}
          id.weights.thrust: {logspace: {start: 0.01, stop: 10, num: 13}}
        """,
    )
    sweep = load_sweep(path)
    assert sweep.spec.axes["task.duration"].expand("task.duration", 0) == [
        1.0,
        1.25,
        1.5,
        1.75,
        2.0,
    ]
    w2 = sweep.spec.axes["id.weights.thrust"].expand("id.weights.thrust", 0)
    assert len(w2) == 13 and w2[0] == 0.01 and w2[4] == 0.1 and w2[8] == 1.0 and w2[12] == 10.0
    assert np.allclose(np.diff(np.log10(w2)), 0.25)


def test_random_axis_is_seeded(tmp_path: Path) -> None:
    body = """
        seed: {seed}
        axes:
          id.weights.thrust: {{random: {{low: 0.01, high: 10, num: 6, log: true}}}}
          sim.thrust_noise: {{random: {{low: 0.0, high: 0.5, num: 3}}}}
        """
    a = load_sweep(write_sweep(tmp_path, body.format(seed=7), "a.yaml"))
    b = load_sweep(write_sweep(tmp_path, body.format(seed=7), "b.yaml"))
    c = load_sweep(write_sweep(tmp_path, body.format(seed=8), "c.yaml"))
    key = "id.weights.thrust"
    sa = a.spec.axes[key].expand(key, a.spec.seed)
    assert sa == b.spec.axes[key].expand(key, b.spec.seed)
    assert sa != c.spec.axes[key].expand(key, c.spec.seed)
    assert len(set(sa)) == 6 and all(0.01 <= v < 10 for v in sa)
    noise = a.spec.axes["sim.thrust_noise"].expand("sim.thrust_noise", 7)
    assert all(0.0 <= v < 0.5 for v in noise)
    assert len(expand_values(a)) == 18
    # Each random axis has its own stream: removing the other axis keeps these samples.
    alone = load_sweep(
        write_sweep(
            tmp_path,
            "seed: 7\naxes:\n  id.weights.thrust: {random: {low: 0.01, high: 10, num: 6, "
            "log: true}}\n",
            "alone.yaml",
        )
    )
    assert alone.spec.axes[key].expand(key, 7) == sa


def test_set_dotted() -> None:
    data: dict[str, Any] = {"id": {"weights": None}, "task": {"start": [1.0, 2.0, 3.0]}}
    set_dotted(data, "id.weights.thrust", 0.5)
    set_dotted(data, "task.start.2", 9.0)
    assert data == {"id": {"weights": {"thrust": 0.5}}, "task": {"start": [1.0, 2.0, 9.0]}}
    with pytest.raises(KeyError, match=r"task\.start has 3 item"):
        set_dotted(data, "task.start.5", 0.0)
    with pytest.raises(KeyError, match=r"id\.weights\.thrust is a number, not a mapping"):
        set_dotted(data, "id.weights.thrust.x", 0.0)


# --------------------------------------------------------------------------------------------
# schema errors
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("body", "match"),
    [
        (
            "axs: {task.duration: [1.0]}\n",
            r"sweep\.yaml: axs: unknown key \(allowed: name, base, mode, axes, combine, seed, set, expect, baseline\)",
        ),
        (
            "axes: {task.duration: {valuez: [1.0]}}\n",
            r"axes\.task\.duration\.valuez: unknown key \(allowed: values, grid, logspace, "
            r"linspace, random\)",
        ),
        (
            "axes: {task.durration: [1.0, 2.0]}\n",
            r"sweep\.yaml: axes\.task\.durration: unknown key \(allowed: type, start, goal, "
            r"duration, hold_after\)",
        ),
        (
            "axes: {id.weight.thrust: [1.0]}\n",
            r"axes\.id\.weight\.thrust: id\.weight: unknown key \(allowed: form, solver, case, "
            r"weights",
        ),
        (
            "axes: {rate_hz.x: [1.0]}\n",
            r"axes\.rate_hz\.x: rate_hz is a number, not a mapping",
        ),
        (
            "axes: {task.duration: [1.0, -1.0]}\n",
            r"axes\.task\.duration: value -1\.0: must be > 0, got -1\.0",
        ),
        (
            "axes: {id.weights.thrust: {logspace: {start: 0, stop: 10, num: 4}}}\n",
            r"axes\.id\.weights\.thrust\.logspace: start and stop must be > 0, got start 0\.0",
        ),
        (
            "axes: {id.weights.thrust: {linspace: {start: 0.1, stop: 1, num: 0}}}\n",
            r"axes\.id\.weights\.thrust\.linspace\.num: must be >= 1, got 0",
        ),
        (
            "axes: {id.weights.thrust: {random: {low: 2, high: 1, num: 3}}}\n",
            r"axes\.id\.weights\.thrust\.random: high must be > low, got low 2\.0, high 1\.0",
        ),
        (
            "axes: {id.weights.thrust: {linspace: {start: a, stop: 1, num: 2}}}\n",
            r"axes\.id\.weights\.thrust\.linspace\.start: must be a number, got string 'a'",
        ),
        (
            "axes: {id.weights.thrust: {values: [1], grid: [2]}}\n",
            r"axes\.id\.weights\.thrust: has 2 axis kinds \(values, grid\), give exactly one",
        ),
        (
            "axes: {id.weights.thrust: []}\n",
            r"axes\.id\.weights\.thrust\.values: must not be an empty list",
        ),
        ("mode: fly\naxes: {task.duration: [1.0]}\n", r"mode: invalid value 'fly'.*plan, simulate"),
        ("axes: {}\n", r"axes: must not be empty"),
        (
            "combine: zip\naxes: {task.duration: [1.0, 2.0], id.weights.thrust: [1.0]}\n",
            r"sweep\.yaml: combine: zip needs the non-grid axes to have the same number of values, got "
            r"task\.duration: 2, id\.weights\.thrust: 1",
        ),
        (
            "axes: {id.weights.thrust: [[1.0, 2.0]]}\n",
            r"axes\.id\.weights\.thrust: value \[1\.0,2\.0\]: list has 2 entries, the robot has 3",
        ),
        (
            "axes: {task.duration: [1.0, 1.0]}\n",
            r"axes: points 0 and 1 have the same values \(task\.duration=1\.0\)",
        ),
        (
            "set: {rate_hz: 0}\naxes: {task.duration: [1.0]}\n",
            r"set\.rate_hz: rate_hz: must be >= 10",
        ),
        (
            "set: {task.duration: 2}\naxes: {task.duration: [1.0]}\n",
            r"sweep\.yaml: set: key task\.duration is both varied \(axes\) and fixed \(set\)",
        ),
    ],
)
def test_schema_errors(tmp_path: Path, body: str, match: str) -> None:
    path = write_sweep(tmp_path, body)
    with pytest.raises(SweepError, match=match) as info:
        expand_points(load_sweep(path))
    assert "\n" not in str(info.value)
    assert isinstance(info.value, DynarmError)


def test_yaml12_numbers_in_sweep_files(tmp_path: Path) -> None:
    """Defect: ``1e-3`` (no dot, no exponent sign) was a string to PyYAML's YAML 1.1 rules."""
    path = write_sweep(
        tmp_path, "axes: {id.weights.thrust: {logspace: {start: 1e-2, stop: 1e1, num: 4}}}\n"
    )
    points = expand_points(load_sweep(path), deep_check=False)
    assert [p.values["id.weights.thrust"] for p in points] == [0.01, 0.1, 1.0, 10.0]
    path = write_sweep(tmp_path, "set: {rate_hz: 1e9}\naxes: {task.duration: [1.0]}\n")
    with pytest.raises(
        SweepError, match=r"set\.rate_hz: rate_hz: must be <= 100000, got 1000000000\.0"
    ):
        expand_points(load_sweep(path), deep_check=False)


def test_missing_base_and_file(tmp_path: Path) -> None:
    path = tmp_path / "s.yaml"
    path.write_text("base: nope.yaml\naxes: {task.duration: [1.0]}\n")
    with pytest.raises(SweepError, match=r"s\.yaml: base: scenario file not found: .*nope\.yaml"):
        load_sweep(path)
    with pytest.raises(SweepError, match=r"missing\.yaml: file not found"):
        load_sweep(tmp_path / "missing.yaml")
    path.write_text("base: x\nbase: y\n")
    with pytest.raises(SweepError, match=r"not valid YAML: .*found duplicate key 'base', line 2"):
        load_sweep(path)


def test_engine_options() -> None:
    assert isinstance(make_engine(), LocalEngine)
    assert make_engine(workers=3) == LocalEngine(workers=3)
    assert make_engine(dask_local=2) == DaskEngine(local_workers=2)
    assert make_engine(scheduler="tcp://h:1") == DaskEngine(scheduler="tcp://h:1")
    with pytest.raises(SweepEngineError, match="--workers and --scheduler are mutually exclusive"):
        make_engine(workers=2, scheduler="tcp://h:1")
    with pytest.raises(SweepEngineError, match="--workers: must be >= 1, got 0"):
        make_engine(workers=0)


def test_flatten_and_pareto() -> None:
    assert flatten({"a": {"b": 1, "c": [2, 3]}, "d": None}) == {
        "a.b": 1,
        "a.c.0": 2,
        "a.c.1": 3,
        "d": None,
    }
    assert is_timing_column("totals.solve_time_us.median")
    assert is_timing_column("point.wall_time")
    assert not is_timing_column("joints.joint1_pitch.peak_abs_tau")
    pts = [(1.0, 5.0), (2.0, 2.0), (3.0, 3.0), (4.0, 1.0), (2.0, 6.0)]
    assert pareto_front(pts) == [0, 1, 3]


# --------------------------------------------------------------------------------------------
# running
# --------------------------------------------------------------------------------------------


def _table_without_timing(path: Path) -> list[dict[str, str]]:
    return [
        {k: v for k, v in row.items() if not is_timing_column(k)} for row in read_table_csv(path)
    ]


def _assert_parquet_equal(a: Path, b: Path) -> None:
    import pyarrow.parquet as pq

    ta, tb = pq.read_table(a), pq.read_table(b)
    assert ta.column_names == tb.column_names
    for name in ta.column_names:
        if is_timing_column(name):
            continue
        ca, cb = ta.column(name).to_pylist(), tb.column(name).to_pylist()
        assert ca == cb, name  # exact: the computation is deterministic


def test_local_and_dask_give_identical_tables(tmp_path: Path, dask_cluster: Any) -> None:
    seen: list[SweepProgress] = []
    local = run_sweep(
        CI_SWEEP, tmp_path / "local", engine=LocalEngine(workers=2), progress=seen.append
    )
    assert (local.total, local.ok, local.failed, local.reused) == (8, 8, 0, 0)
    assert seen[0].done == 0 and seen[0].remaining == 8 and seen[0].last is None
    assert [p.done for p in seen] == list(range(9))
    assert seen[-1].remaining == 0 and seen[-1].failed == 0
    dask = run_sweep(
        CI_SWEEP,
        tmp_path / "dask",
        engine=DaskEngine(scheduler=dask_cluster.scheduler_address),
        report=False,
    )
    assert dask.ok == 8 and dask.engine.startswith("dask scheduler tcp://")
    rows_local = _table_without_timing(local.table_csv)
    rows_dask = _table_without_timing(dask.table_csv)
    assert len(rows_local) == 8
    assert rows_local == rows_dask
    _assert_parquet_equal(local.table_parquet, dask.table_parquet)
    # Rows follow the expansion order; W2 and the metrics are where the docs say.
    assert [r["point.index"] for r in rows_local] == [str(i) for i in range(8)]
    assert [float(r["id.weights.thrust"]) for r in rows_local[::2]] == [0.01, 0.1, 1.0, 10.0]
    tau = [float(r["derived.peak_skeleton_abs_tau"]) for r in rows_local[::2]]
    lam = [float(r["derived.max_thrust"]) for r in rows_local[::2]]
    assert tau == sorted(tau) and lam == sorted(lam, reverse=True)  # the Fig. 6 trade-off
    assert float(rows_local[6]["joints.joint1_pitch.peak_abs_tau"]) > 20.0
    # Every point wrote its log, summary and record; the sweep its report.
    for p in local.points:
        d = tmp_path / "local" / "points" / p.point_id
        assert {f.name for f in d.iterdir()} == {"plan.mcap", "summary.json", "point.json"}
        assert json.loads((d / "point.json").read_text())["values"] == p.values
    html = local.report_html.read_text() if local.report_html else ""
    assert html.count("<svg") == 2 and "Pareto front" in html
    assert local.report_pdf is not None and local.report_pdf.read_bytes().startswith(b"%PDF")
    assert temp_files(tmp_path) == []


def test_failing_point_is_recorded_and_others_complete(tmp_path: Path) -> None:
    path = write_sweep(
        tmp_path,
        """
        set: {rate_hz: 200}
        axes:
          task.duration: [1.0, 0.4]
          id.weights.thrust: [0.1, 1.0]
        """,
    )
    result = run_sweep(path, tmp_path / "out", engine=LocalEngine(workers=2), report=False)
    assert (result.ok, result.failed) == (2, 2)
    failures = result.failures()
    assert [f.index for f in failures] == [2, 3]
    assert {f.error_type for f in failures} == {"InfeasibleIDError"}
    for f in failures:
        record = json.loads((tmp_path / "out" / "points" / f.point_id / "error.json").read_text())
        assert record["error_type"] == "InfeasibleIDError"
        assert "no joint torque and thrust within the limits" in record["error"]
        assert record["values"]["task.duration"] == 0.4
        assert "Traceback" in record["traceback"]
    rows = read_table_csv(result.table_csv)
    assert [r["point.status"] for r in rows] == ["ok", "ok", "failed", "failed"]
    assert rows[2]["point.error_type"] == "InfeasibleIDError"
    assert rows[2]["derived.peak_skeleton_abs_tau"] == ""
    assert rows[0]["derived.peak_skeleton_abs_tau"] != ""
    manifest = json.loads((tmp_path / "out" / "sweep.json").read_text())
    assert manifest["status"] == "complete" and manifest["failed"] == 2
    assert temp_files(tmp_path) == []


def test_killed_local_worker_is_retried(tmp_path: Path) -> None:
    out = tmp_path / "out"
    result = run_sweep(
        CI_SWEEP, out, engine=LocalEngine(workers=2), point_fn=crash_once, report=False
    )
    crashed = next(p for p in result.points if p.index == 3)
    assert (out / f"crashed-{crashed.point_id}").exists()  # the worker really died
    assert (result.ok, result.failed) == (8, 0)
    assert result.results[3].attempts == 2
    summary = out / "points" / crashed.point_id / "summary.json"
    assert json.loads(summary.read_text())["kind"] == "plan"  # complete, not the torn write
    assert [r["point.status"] for r in read_table_csv(result.table_csv)] == ["ok"] * 8
    assert temp_files(tmp_path) == []


def test_point_that_always_kills_its_worker_fails_alone(tmp_path: Path) -> None:
    path = write_sweep(
        tmp_path,
        """
        set: {rate_hz: 200}
        axes:
          id.weights.thrust: [0.1, 1.0, 10.0]
        """,
    )
    out = tmp_path / "out"
    result = run_sweep(
        path,
        out,
        engine=LocalEngine(workers=2, max_retries=1),
        point_fn=crash_always,
        report=False,
    )
    assert [r.status for r in result.results] == ["ok", "failed", "ok"]
    died = result.results[1]
    assert died.error_type == "WorkerDiedError" and "died" in (died.error or "")
    # one crash alongside another point, then 1 + max_retries crashes alone
    assert (out / "crash-count").read_text() == "xxx"
    record = json.loads((out / "points" / died.point_id / "error.json").read_text())
    assert record["error_type"] == "WorkerDiedError"
    assert temp_files(tmp_path) == []


def test_killed_dask_worker_is_retried(tmp_path: Path) -> None:
    # --dask-local: the engine starts its own LocalCluster (2 worker processes); the nanny
    # restarts the killed worker and the scheduler reschedules its task.
    out = tmp_path / "out"
    result = run_sweep(
        CI_SWEEP,
        out,
        engine=DaskEngine(local_workers=2),
        point_fn=crash_once,
        report=False,
    )
    crashed = next(p for p in result.points if p.index == 3)
    assert (out / f"crashed-{crashed.point_id}").exists()
    assert (result.ok, result.failed) == (8, 0)
    assert result.engine == "dask LocalCluster, 2 worker(s)"
    assert [r["point.status"] for r in read_table_csv(result.table_csv)] == ["ok"] * 8
    assert temp_files(tmp_path) == []


def test_interrupt_and_resume(tmp_path: Path) -> None:
    out = tmp_path / "out"

    def stop_after_three(p: SweepProgress) -> None:
        if p.done >= 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(CI_SWEEP, out, engine=LocalEngine(workers=2), progress=stop_after_three)
    manifest = json.loads((out / "sweep.json").read_text())
    assert manifest["status"] == "interrupted"
    finished = {
        d.name: (d / "point.json").stat().st_mtime_ns
        for d in (out / "points").iterdir()
        if (d / "point.json").exists()
    }
    assert 3 <= len(finished) < 8
    assert not (out / "table.csv").exists()
    assert temp_files(tmp_path) == []

    resumed = run_sweep(CI_SWEEP, out, engine=LocalEngine(workers=2), report=False)
    assert resumed.reused == len(finished) and resumed.ran == 8 - len(finished)
    assert resumed.ok == 8
    for pid, mtime in finished.items():  # finished points were not run again
        assert (out / "points" / pid / "point.json").stat().st_mtime_ns == mtime
    assert [r["point.status"] for r in read_table_csv(resumed.table_csv)] == ["ok"] * 8
    assert json.loads((out / "sweep.json").read_text())["status"] == "complete"

    # Delete two points' outputs: only those run again, the table is complete again.
    victims = [resumed.points[1].point_id, resumed.points[6].point_id]
    for pid in victims:
        for f in (out / "points" / pid).iterdir():
            f.unlink()
    before = {
        d.name: (d / "point.json").stat().st_mtime_ns
        for d in (out / "points").iterdir()
        if d.name not in victims
    }
    again = run_sweep(CI_SWEEP, out, engine=LocalEngine(workers=2), report=False)
    assert (again.reused, again.ran, again.ok) == (6, 2, 8)
    assert [r.reused for r in again.results] == [i not in (1, 6) for i in range(8)]
    for pid, mtime in before.items():
        assert (out / "points" / pid / "point.json").stat().st_mtime_ns == mtime
    rows = _table_without_timing(again.table_csv)
    assert rows == _table_without_timing(resumed.table_csv)
    assert temp_files(tmp_path) == []


def test_changed_sweep_does_not_reuse_stale_points(tmp_path: Path) -> None:
    body = "set: {{rate_hz: {rate}}}\naxes:\n  id.weights.thrust: [0.1]\n"
    out = tmp_path / "out"
    engine = LocalEngine(workers=1)
    first = run_sweep(
        write_sweep(tmp_path, body.format(rate=200)), out, engine=engine, report=False
    )
    assert first.ok == 1 and first.reused == 0
    same = run_sweep(write_sweep(tmp_path, body.format(rate=200)), out, engine=engine, report=False)
    assert same.reused == 1 and same.ran == 0  # unchanged: reused
    changed = run_sweep(
        write_sweep(tmp_path, body.format(rate=100)), out, engine=engine, report=False
    )
    assert changed.points[0].point_id == first.points[0].point_id  # same varied values ...
    assert changed.reused == 0 and changed.ok == 1  # ... but a different scenario: re-run
    steps = read_table_csv(changed.table_csv)[0]["totals.steps"]
    assert steps == "101"


def test_unreachable_scheduler(tmp_path: Path) -> None:
    engine = DaskEngine(scheduler="tcp://127.0.0.1:9", connect_timeout=1.0)
    with pytest.raises(SweepEngineError, match="cannot connect to the Dask scheduler"):
        run_sweep(CI_SWEEP, tmp_path / "out", engine=engine, report=False)
