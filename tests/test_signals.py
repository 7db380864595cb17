"""SIGINT / SIGTERM against real ``dynarm`` processes (issue #12, items 2-4 and 9).

Each test starts ``python -m dynarm_cli.cli ...``, waits (bounded) for a moment of the run, sends
the signal and checks: the process stops within 2 s with 130 / 143, prints one line, leaves no
temporary file and no child process, and every file left reads back (a partial log says so in
its name, ``complete = false`` and its step count).

Moments are observed, not guessed: "ready" is when the process has installed its SIGTERM handler
(``SigCgt`` in ``/proc/<pid>/status``: the command is running, nothing written yet), "writing"
when the log's temporary file has grown past its header, "pdf" when the report's temporary PDF
exists. The children's SIGINT is reset to the default, as in an interactive shell (a
non-interactive shell starts background jobs with SIGINT ignored; dynarm handles it anyway).
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import psutil
import pytest

from dynarm_cli.cli.main import main
from dynarm_cli.log import read_log
from dynarm_cli.log.verify import verify_log

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ROOT / "dynarm_cli" / "data" / "default_scenario.yaml"
WAIT = 60.0  # [s] bound on every wait for a moment
STOP = 2.0  # [s] the required stop time

pytestmark = pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs /proc")


def scenario(tmp: Path, hold_after: float, name: str) -> Path:
    """The default scenario held ``hold_after`` [s] at its goal (a long run)."""
    text = DEFAULT.read_text(encoding="utf-8")
    text = re.sub(r"hold_after: 0\.0", f"hold_after: {hold_after}", text)
    text = text.replace("name: fig5_default", f"name: {name}")
    assert f"hold_after: {hold_after}" in text
    path = tmp / f"{name}.yaml"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def long_scenario(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """About 30 s of closed-loop simulation (31 001 steps): never finishes in a test."""
    return scenario(tmp_path_factory.mktemp("scen"), 30.0, "long")


@pytest.fixture(scope="module")
def plan_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A complete plan log to report on."""
    out = tmp_path_factory.mktemp("planned")
    assert main(["plan", "-o", str(out)]) == 0
    return out / "plan.mcap"


def start(args: list[str], cwd: Path) -> subprocess.Popen[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen(
        [sys.executable, "-m", "dynarm_cli.cli", *args],
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


def wait_until(proc: subprocess.Popen[str], moment: Callable[[], bool], what: str) -> None:
    deadline = time.monotonic() + WAIT
    while not moment():
        if proc.poll() is not None:
            pytest.fail(f"the process ended (rc {proc.returncode}) before {what}: {proc.stderr}")
        if time.monotonic() > deadline:
            proc.kill()
            proc.communicate()
            pytest.fail(f"no {what} within {WAIT} s")
        time.sleep(0.01)


def ready(proc: subprocess.Popen[str]) -> Callable[[], bool]:
    """The process handles SIGTERM: dynarm's handlers are installed."""

    def moment() -> bool:
        try:
            status = Path(f"/proc/{proc.pid}/status").read_text()
        except OSError:
            return False
        caught = int(re.search(r"^SigCgt:\s*([0-9a-f]+)", status, re.M)[1], 16)  # type: ignore[index]
        return bool(caught >> (signal.SIGTERM - 1) & 1)

    return moment


def temp_file(directory: Path, name: str, min_size: int = 0) -> Callable[[], bool]:
    """A temporary file of ``name`` of at least ``min_size`` bytes exists in ``directory``."""

    def moment() -> bool:
        for p in directory.glob(f".{name}.*.tmp") if directory.is_dir() else ():
            try:
                if p.stat().st_size >= min_size:
                    return True
            except OSError:
                pass
        return False

    return moment


def interrupt(proc: subprocess.Popen[str], sig: signal.Signals) -> tuple[int, str, float]:
    """Send ``sig``; the exit code, stderr and the stop time [s]; no child may outlive it."""
    children = psutil.Process(proc.pid).children(recursive=True)
    t0 = time.monotonic()
    proc.send_signal(sig)
    try:
        _, err = proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        pytest.fail(f"{sig.name}: the process hung")
    stop = time.monotonic() - t0
    alive = [c.pid for c in children if c.is_running() and c.status() != psutil.STATUS_ZOMBIE]
    assert alive == [], f"child processes left: {alive}"
    return proc.returncode, err, stop


def files_in(directory: Path) -> list[str]:
    """Every file under ``directory`` (relative), temporary ones included."""
    if not directory.exists():
        return []
    return sorted(str(p.relative_to(directory)) for p in directory.rglob("*") if p.is_file())


def check_partial(path: Path, line: str) -> None:
    """``path`` reads back as a partial log whose steps and last time are those of ``line``."""
    match = re.search(r"at t = ([0-9.]+) s; partial log kept: (\S+) \(([0-9]+) steps\)", line)
    assert match is not None, line
    assert Path(match[2]) == path
    log = read_log(path)
    assert not log.complete and log.error.startswith("Interrupted: SIG")
    assert log.partial_note == ""  # no half step, counts agree with the metadata
    assert log.n_steps == int(match[3]) > 0
    assert f"{log.t[-1]:.3f}" == match[1]
    assert verify_log(path).ok


def one_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    return lines[0]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_simulate_interrupted_while_writing_keeps_a_partial_log(
    sig: signal.Signals, long_scenario: Path, tmp_path: Path
) -> None:
    out = tmp_path / "out"
    out.mkdir()
    # a killed earlier run's temporary file: its process is gone
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], check=True,
                          capture_output=True, text=True)  # fmt: skip
    stale = out / f".sim.mcap.{int(dead.stdout)}.0123abcd.tmp"
    stale.write_bytes(b"\0" * 1000)
    proc = start(["simulate", str(long_scenario), "-o", str(out)], tmp_path)
    wait_until(proc, temp_file(out, "sim.mcap", 100_000), "a growing sim.mcap temporary file")
    code, err, stop = interrupt(proc, sig)
    assert code == 128 + sig and stop < STOP
    line = one_line(err)
    assert line.startswith(f"dynarm: interrupted ({sig.name}) at t = ")
    assert files_in(out) == ["sim.partial.mcap"]  # no temporary file, the stale one removed
    check_partial(out / "sim.partial.mcap", line)


@pytest.mark.parametrize(
    ("command", "sig"),
    [("simulate", signal.SIGTERM), ("plan", signal.SIGINT), ("plan", signal.SIGTERM)],
)
def test_interrupt_during_set_up_writes_nothing(
    command: str, sig: signal.Signals, long_scenario: Path, tmp_path: Path
) -> None:
    out = tmp_path / "out"
    proc = start([command, str(long_scenario), "-o", str(out)], tmp_path)
    wait_until(proc, ready(proc), "the signal handlers")
    code, err, stop = interrupt(proc, sig)
    assert code == 128 + sig and stop < STOP
    assert one_line(err) == f"dynarm: interrupted ({sig.name}); nothing written"
    assert files_in(out) == []


def test_plan_interrupted_in_its_first_pass_writes_nothing(
    long_scenario: Path, tmp_path: Path
) -> None:
    """The plan's log is open (its temporary file exists) but no step is logged yet."""
    out = tmp_path / "out"
    proc = start(["plan", str(long_scenario), "-o", str(out)], tmp_path)
    wait_until(proc, temp_file(out, "plan.mcap"), "the plan.mcap temporary file")
    time.sleep(0.5)  # inside the first pass (IK of 31 001 steps: several seconds)
    code, err, stop = interrupt(proc, signal.SIGINT)
    assert code == 130 and stop < STOP
    assert one_line(err) == "dynarm: interrupted (SIGINT); nothing written"
    assert files_in(out) == []


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_report_interrupted_while_writing_the_pdf_writes_nothing(
    sig: signal.Signals, plan_log: Path, tmp_path: Path
) -> None:
    out = tmp_path / "report"
    proc = start(["report", str(plan_log), "-o", str(out)], tmp_path)
    wait_until(proc, temp_file(out, "report.pdf"), "the report.pdf temporary file")
    code, err, stop = interrupt(proc, sig)
    assert code == 128 + sig and stop < STOP, err
    assert one_line(err) == f"dynarm: interrupted ({sig.name}); nothing written"
    assert files_in(out) == []


def test_report_interrupted_while_loading_writes_nothing(plan_log: Path, tmp_path: Path) -> None:
    out = tmp_path / "report"
    proc = start(["report", str(plan_log), "-o", str(out)], tmp_path)
    wait_until(proc, ready(proc), "the signal handlers")
    code, err, stop = interrupt(proc, signal.SIGINT)
    assert code == 130 and stop < STOP
    assert one_line(err) == "dynarm: interrupted (SIGINT); nothing written"
    assert files_in(out) == []


def test_run_interrupted_in_its_simulation_names_what_it_kept(tmp_path: Path) -> None:
    """``dynarm run``: the plan finished (complete files), the simulation is kept as partial."""
    scen = scenario(tmp_path, 3.0, "short")
    out = tmp_path / "out"
    proc = start(["run", str(scen), "-o", str(out)], tmp_path)
    wait_until(proc, temp_file(out / "sim", "sim.mcap", 100_000), "the simulation's log")
    code, err, stop = interrupt(proc, signal.SIGINT)
    assert code == 130 and stop < STOP
    line = one_line(err)
    plan_files = f"{out / 'plan' / 'plan.mcap'}, {out / 'plan' / 'summary.json'}"
    assert line.endswith(f"; complete files written before it: {plan_files}")
    assert files_in(out) == ["plan/plan.mcap", "plan/summary.json", "sim/sim.partial.mcap"]
    assert read_log(out / "plan" / "plan.mcap").complete
    check_partial(out / "sim" / "sim.partial.mcap", line)


def test_soak_random_interrupts_into_one_directory(long_scenario: Path, tmp_path: Path) -> None:
    """Consecutive runs into one directory, each stopped by SIGINT, SIGTERM or SIGKILL at a
    random moment; then one finished run. Every file left reads back, none is temporary."""
    import json
    import random

    rng = random.Random(12)
    out = tmp_path / "out"
    sigs = [signal.SIGINT, signal.SIGTERM, signal.SIGKILL]
    for k in range(6):
        sig = sigs[k % 3]
        proc = start(["simulate", str(long_scenario), "-o", str(out)], tmp_path)
        wait_until(proc, ready(proc), "the signal handlers")
        time.sleep(rng.uniform(0.0, 2.0))
        code, err, stop = interrupt(proc, sig)
        if sig == signal.SIGKILL:
            assert code == -signal.SIGKILL
        else:
            assert code == 128 + sig and stop < STOP, err
            one_line(err)
    assert main(["plan", "-o", str(out)]) == 0  # a finished run into the same directory
    names = files_in(out)
    assert [n for n in names if n.endswith(".tmp")] == [], names
    assert {"plan.mcap", "summary.json"} <= set(names)
    for name in names:
        if name.endswith(".mcap"):
            log = read_log(out / name)
            assert log.complete == (".partial." not in name), name
        else:
            assert name == "summary.json"
            json.loads((out / name).read_text())
