"""SIGINT / SIGTERM / SIGKILL against a real ``dynarm sweep`` on Dask (issue #12).

``--dask-local 2``: the sweep starts a ``LocalCluster`` whose worker processes are its children.
An interrupt stops it within 2 s with 130 / 143 and one line, terminates those workers (no child
process left), keeps the finished points, marks ``sweep.json`` ``interrupted`` and leaves no
temporary file; SIGINT goes to the whole process group, as a Ctrl-C does (the workers ignore it).
After a ``kill -9`` the workers exit by themselves and the next run resumes.

``--scheduler ADDR``: a cluster started here (``dask scheduler`` + ``dask worker``) that the
sweep must not shut down: an interrupt cancels the sweep's points (a running one stops at its
next step), closes the client and leaves the cluster running and idle.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import psutil
import pytest

from dynarm_cli.sweep.api import manifest_status
from tests.test_signals import STOP, WAIT, one_line
from tests.test_sweep_signals import finished_points, points_done, status, temp_files

ROOT = Path(__file__).resolve().parents[1]

pytestmark = [
    pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs /proc"),
    pytest.mark.filterwarnings("ignore::ResourceWarning"),
]
pytest.importorskip("distributed")

ENV = {**os.environ, "PYTHONPATH": str(ROOT)}
#: Points of :func:`sweep_file`.
POINTS = 4


def sweep_file(tmp: Path, hold_after: float = 1.0) -> Path:
    """4 points of ci_sweep at 1 kHz, the task held ``hold_after`` [s] (points of about 1 s)."""
    path = tmp / "dask_sweep.yaml"
    path.write_text(
        f"""name: dask_sig_sweep
base: {ROOT / "scenarios" / "fig5_case_C.yaml"}
mode: plan
set:
  rate_hz: 1000
  task.hold_after: {hold_after}
axes:
  id.weights.thrust: {{grid: [0.1, 1.0]}}
  planner.acceleration: {{grid: [pinv, consistent]}}
""",
        encoding="utf-8",
    )
    return path


def _own_group_and_default_sigint() -> None:
    """In the child: its own process group (a Ctrl-C is sent to it), SIGINT not ignored."""
    os.setpgrp()
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start(args: list[str], cwd: Path) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "dynarm_cli.cli", *args],
        cwd=cwd,
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_own_group_and_default_sigint,
    )


def kill_all(procs: list[psutil.Process]) -> None:
    for p in procs:
        with contextlib.suppress(psutil.Error):
            p.kill()
    psutil.wait_procs(procs, timeout=5)


def wait_for(proc: subprocess.Popen[str], moment: Callable[[], bool], what: str) -> None:
    deadline = time.monotonic() + WAIT
    while not moment():
        if proc.poll() is not None:
            _, err = proc.communicate()
            pytest.fail(f"the sweep ended (rc {proc.returncode}) before {what}: {err}")
        if time.monotonic() > deadline:
            kill_all(psutil.Process(proc.pid).children(recursive=True))
            proc.kill()
            proc.communicate()
            pytest.fail(f"no {what} within {WAIT} s")
        time.sleep(0.02)


def alive(procs: list[psutil.Process]) -> list[int]:
    return [p.pid for p in procs if p.is_running() and p.status() != psutil.STATUS_ZOMBIE]


def interrupt(
    proc: subprocess.Popen[str], sig: signal.Signals, *, group: bool
) -> tuple[int, str, float, list[psutil.Process]]:
    """Send ``sig`` to the sweep (``group``: to its process group, as a Ctrl-C does); the exit
    code, stderr, the stop time [s] and the sweep's child processes at the signal."""
    children = psutil.Process(proc.pid).children(recursive=True)
    for child in children:  # its command line, read while it runs
        child.info = {"cmdline": " ".join(child.cmdline())}
    t0 = time.monotonic()
    if group:
        os.killpg(proc.pid, sig)
    else:
        proc.send_signal(sig)
    try:
        _, err = proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        kill_all([*children, psutil.Process(proc.pid)])
        proc.communicate()
        pytest.fail(f"{sig.name}: the sweep hung")
    return proc.returncode, err, time.monotonic() - t0, children


def interrupted_count(line: str, sig: signal.Signals, out: Path) -> int:
    match = re.match(
        rf"dynarm: interrupted \({sig.name}\); sweep {re.escape(str(out))}: ([0-9]) of {POINTS} points "
        r"done, kept; sweep.json marked interrupted; complete files written before it: ",
        line,
    )
    assert match is not None, line
    return int(match[1])


def assert_complete(out: Path, points: list[str]) -> None:
    for point in points:
        assert (out / "points" / point / "plan.mcap").is_file()
        assert (out / "points" / point / "summary.json").is_file()
        assert not list((out / "points" / point).glob("*.partial.mcap"))


@pytest.mark.parametrize(
    ("sig", "group"), [(signal.SIGINT, True), (signal.SIGTERM, False)], ids=["SIGINT", "SIGTERM"]
)
def test_dask_local_sweep_interrupted_while_points_run(
    sig: signal.Signals, group: bool, tmp_path: Path
) -> None:
    out = tmp_path / "out"
    proc = start(["sweep", str(sweep_file(tmp_path)), "--dask-local", "2", "-o", str(out)],
                 tmp_path)  # fmt: skip
    wait_for(proc, points_done(out, 1), "a finished point")
    code, err, stop, children = interrupt(proc, sig, group=group)
    try:
        workers = [c for c in children if "spawn_main" in c.info["cmdline"]]
        assert len(workers) == 2  # the LocalCluster's worker processes are the sweep's children
        assert code == 128 + sig and stop < STOP, err
        assert alive(children) == [], "child processes left"
        count = interrupted_count(one_line(err), sig, out)
        kept = finished_points(out)
        assert 1 <= len(kept) == count < POINTS  # no point finished after the interrupt's count
        assert status(out) == manifest_status(out) == "interrupted"
        assert temp_files(out) == []
        assert not (out / "table.csv").exists()
        assert_complete(out, kept)
    finally:
        kill_all(children)


def test_dask_local_sweep_killed_then_resumed(tmp_path: Path) -> None:
    out = tmp_path / "out"
    sweep = sweep_file(tmp_path)
    proc = start(["sweep", str(sweep), "--dask-local", "2", "-o", str(out)], tmp_path)
    wait_for(proc, points_done(out, 1), "a finished point")
    children = psutil.Process(proc.pid).children(recursive=True)
    try:
        proc.kill()
        proc.communicate(timeout=20)
        # Dask's worker processes exit when their parent's pipe closes
        _, left = psutil.wait_procs(children, timeout=STOP)
        assert left == [], f"processes left after kill -9: {[c.pid for c in left]}"
    finally:
        kill_all(children)
    assert status(out) == "running" and manifest_status(out) == "interrupted"
    kept = finished_points(out)
    resumed = start(["sweep", str(sweep), "--dask-local", "1", "-o", str(out), "--no-report"],
                    tmp_path)  # fmt: skip
    try:
        stdout, err = resumed.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        kill_all(
            [*psutil.Process(resumed.pid).children(recursive=True), psutil.Process(resumed.pid)]
        )
        resumed.communicate()
        pytest.fail("the resumed sweep hung")
    assert resumed.returncode == 0, err
    assert f"{POINTS} ok, 0 failed, {len(kept)} reused" in stdout
    assert status(out) == manifest_status(out) == "complete"
    assert temp_files(out) == []  # the killed workers' temporary files are gone
    assert len(finished_points(out)) == POINTS


@pytest.fixture(scope="module")
def scheduler(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, Any]]:
    """A cluster the sweep joins: ``dask scheduler`` and ``dask worker`` (2 processes) started
    here, and a client of it to look at it."""
    from distributed import Client

    tmp = tmp_path_factory.mktemp("cluster")
    file = tmp / "scheduler.json"
    cli = [sys.executable, "-m"]
    started: list[subprocess.Popen[bytes]] = []
    client: Any = None
    try:
        started.append(subprocess.Popen(
            [*cli, "distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0",
             "--no-dashboard", "--scheduler-file", str(file)],
            cwd=tmp, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        ))  # fmt: skip
        deadline = time.monotonic() + WAIT
        while not file.exists():
            assert time.monotonic() < deadline, "the scheduler did not start"
            time.sleep(0.05)
        address = str(json.loads(file.read_text())["address"])
        started.append(subprocess.Popen(
            [*cli, "distributed.cli.dask_worker", address, "--nworkers", "2",
             "--nthreads", "1", "--no-dashboard"],
            cwd=tmp, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        ))  # fmt: skip
        client = Client(address, timeout=WAIT, set_as_default=False)
        client.wait_for_workers(2, timeout=WAIT)
        yield address, client
    finally:
        if client is not None:
            client.close()
        procs = []
        for p in started:
            with_children = [psutil.Process(p.pid)]
            with contextlib.suppress(psutil.Error):
                with_children += with_children[0].children(recursive=True)
            procs += with_children
        kill_all(procs)
        for p in started:
            p.wait(timeout=5)


def keys_on_workers(client: Any) -> list[str]:
    held = client.run(lambda dask_worker: list(dask_worker.state.tasks))
    return [key for keys in held.values() for key in keys]


@pytest.mark.parametrize("sig", [signal.SIGINT], ids=["SIGINT"])
def test_sweep_on_a_joined_cluster_interrupted_leaves_it_running(
    sig: signal.Signals, scheduler: tuple[str, Any], tmp_path: Path
) -> None:
    address, client = scheduler
    out = tmp_path / "out"
    proc = start(["sweep", str(sweep_file(tmp_path)), "--scheduler", address, "-o",
                  str(out)], tmp_path)  # fmt: skip
    wait_for(proc, points_done(out, 1), "a finished point")
    code, err, stop, children = interrupt(proc, sig, group=True)
    assert children == []  # the workers are the cluster's, not the sweep's
    assert code == 128 + sig and stop < STOP, err
    count = interrupted_count(one_line(err), sig, out)
    assert status(out) == manifest_status(out) == "interrupted"
    # The sweep's points are cancelled: the workers go idle (a point past its last step, writing
    # its summary, may finish first, complete), and nothing of a cancelled point is kept.
    deadline = time.monotonic() + WAIT
    while keys_on_workers(client):
        assert time.monotonic() < deadline, f"points still run: {keys_on_workers(client)}"
        time.sleep(0.05)
    kept = finished_points(out)
    assert 1 <= count <= len(kept) <= count + 2 <= POINTS
    assert temp_files(out) == []
    assert_complete(out, kept)
    # the cluster runs on, with both workers
    assert len(client.scheduler_info(n_workers=-1)["workers"]) == 2
    assert client.submit(sum, [1, 2], pure=False).result(timeout=WAIT) == 3


# --------------------------------------------------------------------------------------------
# the pieces, in this process
# --------------------------------------------------------------------------------------------


def _tasks(out: Path) -> list[Any]:
    from dynarm_cli.sweep.api import make_tasks
    from dynarm_cli.sweep.points import expand_points
    from dynarm_cli.sweep.spec import load_sweep

    sweep = load_sweep(ROOT / "scenarios" / "sweeps" / "ci_sweep.yaml")
    return make_tasks(sweep, expand_points(sweep, deep_check=False), out)


def test_a_cancelled_point_stops_at_its_next_step_and_keeps_nothing(tmp_path: Path) -> None:
    from dynarm_cli.sweep.runner import PointCancelled, cancel_check, run_point

    task = _tasks(tmp_path)[0]
    calls = 0

    def cancelled_after_some_steps() -> bool:
        nonlocal calls
        calls += 1
        return calls > 50  # the point has logged steps: its writer would keep a partial log

    with cancel_check(cancelled_after_some_steps), pytest.raises(PointCancelled, match="step 50"):
        run_point(task)
    assert calls == 51
    assert sorted(p.name for p in task.point_dir.iterdir()) == []  # no log, partial or not
    assert run_point(task).status == "ok"  # outside the block the point runs to its end


def test_a_point_cancelled_before_it_starts_touches_nothing(tmp_path: Path) -> None:
    from dynarm_cli.sweep.runner import PointCancelled, cancel_check, run_point

    task = _tasks(tmp_path)[0]
    with cancel_check(lambda: True), pytest.raises(PointCancelled, match="before it started"):
        run_point(task)
    assert not task.point_dir.exists()


def test_run_cancellable_outside_a_worker_runs_the_point(tmp_path: Path) -> None:
    from dynarm_cli.sweep.dask_support import run_cancellable
    from dynarm_cli.sweep.runner import run_point

    task = _tasks(tmp_path)[0]
    assert run_cancellable(run_point, task, "key").status == "ok"


class _ResultLostEngine:
    """Runs the first point to its end, then is interrupted before its result arrives (the
    result was on its way from the worker): the point is finished on disk only."""

    def run(self, tasks: Any, point_fn: Any, on_result: Any) -> None:
        point_fn(tasks[0])
        raise KeyboardInterrupt

    def describe(self) -> str:
        return "lossy"


def test_an_interrupted_sweep_counts_the_points_finished_on_disk(tmp_path: Path) -> None:
    from dynarm_cli.interrupts import exception_notes
    from dynarm_cli.sweep.api import run_sweep

    out = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt) as info:
        run_sweep(ROOT / "scenarios" / "sweeps" / "ci_sweep.yaml", out, engine=_ResultLostEngine())
    assert f"sweep {out}: 1 of 8 points done, kept" in exception_notes(info.value)[0]
    manifest = json.loads((out / "sweep.json").read_text())
    assert (manifest["status"], manifest["ok"], manifest["reused"]) == ("interrupted", 1, 0)


def test_the_stop_silences_every_dask_logger_and_restores_them() -> None:
    import logging

    from dynarm_cli.sweep.dask_support import quiet_distributed

    client_log = logging.getLogger("distributed.client")  # Dask sets its level: warning
    level = client_log.level
    with quiet_distributed():
        assert not client_log.isEnabledFor(logging.CRITICAL)
        assert not logging.getLogger("distributed.scheduler").isEnabledFor(logging.CRITICAL)
    assert client_log.level == level
