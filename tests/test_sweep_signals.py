"""SIGINT / SIGTERM / SIGKILL against a real ``dynarm sweep`` with a local pool (issue #12).

Each test starts ``python -m dynarm_cli.cli sweep ... --workers 2``, waits (bounded) for a
moment of the run (some points finished, or the report's PDF being written), signals the sweep's
process only, and checks: it stops within 2 s with 130 / 143 and one line, terminates its
workers (no child process left: workers, forkserver, resource tracker), keeps the finished
points, marks ``sweep.json`` ``interrupted`` and leaves no temporary file. After a ``kill -9``
the workers exit by themselves and the next run resumes, removing the dead processes' files.
"""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import psutil
import pytest

from dynarm_cli.sweep.api import manifest_status, run_sweep
from tests.test_signals import STOP, WAIT, files_in, interrupt, one_line, start, temp_file

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs /proc")


def sweep_file(tmp: Path, hold_after: float) -> Path:
    """The 8 points of ci_sweep at 1 kHz, the task held ``hold_after`` [s] (longer points)."""
    path = tmp / f"sweep_{hold_after:g}.yaml"
    path.write_text(
        f"""name: sig_sweep
base: {ROOT / "scenarios" / "fig5_case_C.yaml"}
mode: plan
set:
  rate_hz: 1000
  task.hold_after: {hold_after}
axes:
  id.weights.thrust: {{logspace: {{start: 0.01, stop: 10, num: 4}}}}
  planner.acceleration: {{grid: [pinv, consistent]}}
""",
        encoding="utf-8",
    )
    return path


def finished_points(out: Path) -> list[str]:
    return sorted(p.parent.name for p in (out / "points").glob("*/point.json"))


def points_done(out: Path, n: int) -> Callable[[], bool]:
    return lambda: (out / "points").is_dir() and len(finished_points(out)) >= n


def wait_for(proc: subprocess.Popen[str], moment: Callable[[], bool], what: str) -> None:
    deadline = time.monotonic() + WAIT
    while not moment():
        if proc.poll() is not None:
            pytest.fail(f"the sweep ended (rc {proc.returncode}) before {what}")
        if time.monotonic() > deadline:
            proc.kill()
            proc.communicate()
            pytest.fail(f"no {what} within {WAIT} s")
        time.sleep(0.02)


def temp_files(out: Path) -> list[str]:
    return [name for name in files_in(out) if name.endswith(".tmp")]


def status(out: Path) -> str:
    return str(json.loads((out / "sweep.json").read_text())["status"])


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_sweep_interrupted_while_points_run(sig: signal.Signals, tmp_path: Path) -> None:
    out = tmp_path / "out"
    proc = start(["sweep", str(sweep_file(tmp_path, 3.0)), "--workers", "2", "-o", str(out)],
                 tmp_path)  # fmt: skip
    wait_for(proc, points_done(out, 1), "a finished point")
    code, err, stop = interrupt(proc, sig)  # no child process outlives it
    assert code == 128 + sig and stop < STOP, err
    line = one_line(err)
    match = re.match(
        rf"dynarm: interrupted \({sig.name}\); sweep {re.escape(str(out))}: ([0-9]) of 8 points "
        r"done, kept; sweep.json marked interrupted; complete files written before it: ",
        line,
    )
    assert match is not None, line
    kept = finished_points(out)
    assert 1 <= len(kept) == int(match[1]) < 8
    assert status(out) == manifest_status(out) == "interrupted"
    assert temp_files(out) == []
    assert not (out / "table.csv").exists()
    for point in kept:  # the finished points are complete
        assert (out / "points" / point / "plan.mcap").is_file()
        assert (out / "points" / point / "summary.json").is_file()


def test_sweep_interrupted_while_drawing_its_report(tmp_path: Path) -> None:
    out = tmp_path / "out"
    proc = start(["sweep", str(sweep_file(tmp_path, 0.0)), "--workers", "2", "-o", str(out)],
                 tmp_path)  # fmt: skip
    wait_for(proc, temp_file(out, "report.pdf"), "the report.pdf temporary file")
    code, err, stop = interrupt(proc, signal.SIGINT)
    assert code == 130 and stop < STOP, err
    line = one_line(err)
    assert line.startswith(
        f"dynarm: interrupted (SIGINT); sweep {out}: 8 of 8 points done, kept; "
        "sweep.json marked interrupted"
    ), line
    assert status(out) == "interrupted"  # not "complete" without its report
    assert not (out / "report.pdf").exists()
    assert temp_files(out) == []
    assert len(finished_points(out)) == 8


def test_sweep_killed_then_resumed(tmp_path: Path) -> None:
    out = tmp_path / "out"
    sweep = sweep_file(tmp_path, 3.0)
    proc = start(["sweep", str(sweep), "--workers", "2", "-o", str(out)], tmp_path)
    wait_for(proc, points_done(out, 1), "a finished point")
    children = psutil.Process(proc.pid).children(recursive=True)
    assert len(children) >= 3  # the forkserver, the resource tracker, the workers
    proc.kill()
    proc.communicate()
    _, alive = psutil.wait_procs(children, timeout=STOP)  # the workers notice and exit
    assert alive == [], f"processes left after kill -9: {[c.pid for c in alive]}"
    assert status(out) == "running" and manifest_status(out) == "interrupted"
    kept = finished_points(out)
    resumed = start(["sweep", str(sweep), "--workers", "2", "-o", str(out), "--no-report"],
                    tmp_path)  # fmt: skip
    stdout, err = resumed.communicate(timeout=120)
    assert resumed.returncode == 0, err
    assert f"8 ok, 0 failed, {len(kept)} reused" in stdout
    assert status(out) == manifest_status(out) == "complete"
    assert temp_files(out) == []  # the killed processes' temporary files are gone
    assert len(finished_points(out)) == 8


class SerialEngine:
    """Runs the points in this process (no pool): the engine of the in-process tests."""

    def run(self, tasks: Any, point_fn: Any, on_result: Any) -> None:
        for task in tasks:
            on_result(point_fn(task))

    def describe(self) -> str:
        return "serial"


def test_a_sweep_whose_report_failed_is_not_complete(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from dynarm_cli.sweep import report

    def broken(*_: object) -> None:
        raise RuntimeError("the report broke")

    monkeypatch.setattr(report, "write_report", broken)
    out = tmp_path / "out"
    with pytest.raises(RuntimeError, match="the report broke"):
        run_sweep(ROOT / "scenarios" / "sweeps" / "ci_sweep.yaml", out, engine=SerialEngine())
    assert status(out) == manifest_status(out) == "failed"
    assert len(finished_points(out)) == 8 and temp_files(out) == []


def test_manifest_status_of_a_dead_run_is_interrupted(tmp_path: Path) -> None:
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], check=True,
                          capture_output=True, text=True)  # fmt: skip
    manifest = tmp_path / "sweep.json"
    assert manifest_status(tmp_path) is None
    record = {"status": "running", "host": socket.gethostname(), "pid": int(dead.stdout)}
    manifest.write_text(json.dumps(record))
    assert manifest_status(tmp_path) == "interrupted"
    manifest.write_text(json.dumps({**record, "pid": os.getpid()}))  # this process runs
    assert manifest_status(tmp_path) == "running"
    manifest.write_text(json.dumps({**record, "status": "complete"}))
    assert manifest_status(tmp_path) == "complete"
