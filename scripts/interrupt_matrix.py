"""Interrupt matrix: run dynarm commands, signal them at a moment, tabulate what is left.

    .venv/bin/python scripts/interrupt_matrix.py OUT [--src TREE] [--ignored-sigint]

Each case starts ``python -m dynarm_cli.cli ...`` (with ``TREE`` first on ``PYTHONPATH``, default
this repository), waits for its moment (a fixed delay, or until the log's temporary file has
grown past 100 kB), sends SIGINT or SIGTERM and prints one Markdown row: the exit code, the time
from the signal to the exit, the last stderr line, and every file left in the case's directory
(each ``.mcap`` read back by ``read_log``). The children get SIGINT at its default, as from an
interactive shell; ``--ignored-sigint`` keeps it ignored, as a non-interactive shell starts
background jobs. Takes about two minutes.
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ROOT / "dynarm_cli" / "data" / "default_scenario.yaml"


def scenario(out: Path, name: str, hold_after: float) -> Path:
    """The default scenario held ``hold_after`` [s] at its goal."""
    text = re.sub(r"hold_after: 0\.0", f"hold_after: {hold_after}", DEFAULT.read_text())
    path = out / f"{name}.yaml"
    path.write_text(text.replace("name: fig5_default", f"name: {name}"))
    return path


def grown_temp(directory: Path) -> bool:
    """A ``.*.mcap.*.tmp`` of more than 100 kB exists under ``directory``."""
    for p in directory.rglob(".*.mcap.*.tmp") if directory.exists() else ():
        try:
            if p.stat().st_size > 100_000:
                return True
        except OSError:
            pass
    return False


def describe(directory: Path, env: dict[str, str]) -> str:
    """Every file under ``directory``, logs with what ``read_log`` says of them."""
    rows = []
    for p in sorted(directory.rglob("*")) if directory.exists() else ():
        if not p.is_file():
            continue
        note = ""
        if p.suffix == ".mcap":
            code = (
                "import sys; from dynarm_cli.log import read_log; log = read_log(sys.argv[1]); "
                "print(f'complete={log.complete}, {log.n_steps} steps {log.partial_note}')"
            )
            done = subprocess.run(
                [sys.executable, "-c", code, str(p)], env=env, capture_output=True, text=True
            )
            note = f" ({done.stdout.strip() or 'unreadable: ' + done.stderr.strip()[-120:]})"
        rows.append(f"{p.relative_to(directory)}{note}")
    return "<br>".join(rows) or "nothing"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--src", type=Path, default=ROOT)
    parser.add_argument("--ignored-sigint", action="store_true")
    args = parser.parse_args()
    out: Path = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, "PYTHONPATH": str(args.src)}
    long_s, short_s = scenario(out, "long", 10.0), scenario(out, "short", 3.0)
    sim = out / "ref_sim"
    subprocess.run(
        [sys.executable, "-m", "dynarm_cli.cli", "simulate", "-o", str(sim)],
        env=env,
        check=True,
        capture_output=True,
    )
    log = str(sim / "sim.mcap")
    cases: list[tuple[list[str], signal.Signals, float | None]] = [
        (["plan", str(long_s)], signal.SIGINT, 1.0),
        (["plan", str(long_s)], signal.SIGTERM, 1.0),
        (["simulate", str(long_s)], signal.SIGINT, 1.0),
        (["simulate", str(long_s)], signal.SIGINT, None),
        (["simulate", str(long_s)], signal.SIGTERM, None),
        (["report", log], signal.SIGINT, 1.2),
        (["export", log, "--format", "csv"], signal.SIGINT, 0.7),
        (["analyze", log], signal.SIGTERM, 1.2),
        (["tune"], signal.SIGINT, 3.0),
        (["run", str(short_s)], signal.SIGINT, None),
    ]
    print("| command | signal | moment | exit | stop [s] | stderr | left on disk |")
    print("|---|---|---|---|---|---|---|")
    for i, (cmd, sig, delay) in enumerate(cases):
        case = out / f"case{i:02d}"
        target = case / "o.csv" if cmd[0] == "export" else case
        preexec = (
            None if args.ignored_sigint else lambda: signal.signal(signal.SIGINT, signal.SIG_DFL)
        )
        proc = subprocess.Popen(
            [sys.executable, "-m", "dynarm_cli.cli", *cmd, "-o", str(target)],
            env=env,
            cwd=out,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            preexec_fn=preexec,
        )
        t0 = time.monotonic()
        if delay is not None:
            time.sleep(delay)
            moment = f"after {delay} s"
        else:
            while not grown_temp(case) and time.monotonic() - t0 < 60 and proc.poll() is None:
                time.sleep(0.01)
            moment = f"log writing ({time.monotonic() - t0:.1f} s)"
        if proc.poll() is not None:
            moment += ", finished before the signal"
        ts = time.monotonic()
        proc.send_signal(sig)
        try:
            _, err = proc.communicate(timeout=20)
            stop = f"{time.monotonic() - ts:.2f}"
        except subprocess.TimeoutExpired:
            proc.kill()
            _, err = proc.communicate()
            stop = "hung (killed after 20 s)"
        lines = [line for line in err.splitlines() if line.strip()]
        last = f"{len(lines)} lines: `{lines[-1][:160]}`" if lines else "(none)"
        command = " ".join(["dynarm", cmd[0], *(Path(a).name for a in cmd[1:])])
        print(
            f"| {command} | {sig.name} | {moment} | {proc.returncode} | {stop} | {last} "
            f"| {describe(case, env)} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
