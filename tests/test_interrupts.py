"""The interrupt building blocks (dynarm_cli/interrupts.py, log/atomic.py) in-process."""

from __future__ import annotations

import contextlib
import pickle
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from dynarm_cli.cli.main import interrupted_line
from dynarm_cli.interrupts import (
    Interrupted,
    add_note,
    deferred_signals,
    exception_notes,
    handle_signals,
    interrupt_in_chain,
    received_signal,
)
from dynarm_cli.log import McapLogWriter, partial_log_path, read_log
from dynarm_cli.log.atomic import Committed, atomic_write, recorded_outputs, remove_stale_temps
from tests.test_log import make_meta, make_records


def dead_pid() -> int:
    """The process id of a process that has ended."""
    done = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        check=True,
        capture_output=True,
        text=True,
    )
    return int(done.stdout)


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_handle_signals_raises_interrupted_and_restores_the_handlers(
    sig: signal.Signals, code: int
) -> None:
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    with pytest.raises(Interrupted, match=sig.name) as info, handle_signals():
        signal.raise_signal(sig)
    assert info.value.signum == sig and info.value.exit_code == code
    assert {s: signal.getsignal(s) for s in before} == before
    assert received_signal() is None  # reset with the handlers


def test_a_second_signal_during_the_stop_is_ignored() -> None:
    cleaned = False
    with pytest.raises(Interrupted, match="SIGINT"), handle_signals():
        try:
            signal.raise_signal(signal.SIGINT)
        finally:
            signal.raise_signal(signal.SIGTERM)  # a second Ctrl-C / kill during the clean-up
            cleaned = True
            assert received_signal() == signal.SIGINT
    assert cleaned


def test_handle_signals_obeys_a_sigint_the_parent_ignored() -> None:
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with pytest.raises(Interrupted), handle_signals():
            signal.raise_signal(signal.SIGINT)
        assert signal.getsignal(signal.SIGINT) == signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, previous)


def test_deferred_signals_hold_the_signal_to_the_end_of_the_section() -> None:
    steps = []
    with pytest.raises(Interrupted), handle_signals():
        with deferred_signals():
            signal.raise_signal(signal.SIGTERM)
            steps.append("after the signal")
            with deferred_signals():  # nested: still held
                steps.append("nested")
            steps.append("end of the section")
        steps.append("never")
    assert steps == ["after the signal", "nested", "end of the section"]


def test_deferred_signals_without_handlers_redeliver_to_the_default_handler() -> None:
    handler = signal.getsignal(signal.SIGINT)
    steps = []
    with pytest.raises(KeyboardInterrupt), deferred_signals():
        signal.raise_signal(signal.SIGINT)
        steps.append("section finished")
    assert steps == ["section finished"]
    assert signal.getsignal(signal.SIGINT) is handler


def test_interrupted_pickles_with_its_time() -> None:
    exc = Interrupted(signal.SIGTERM)
    exc.at_time = 1.25
    back = pickle.loads(pickle.dumps(exc))
    assert isinstance(back, Interrupted) and back.signum == 15 and back.at_time == 1.25


def test_interrupt_in_chain_finds_the_interrupt_behind_a_clean_up_error() -> None:
    with pytest.raises(AssertionError) as info:
        try:
            raise Interrupted(signal.SIGINT)
        except Interrupted:
            raise AssertionError("No offset for object 12") from None
    # `from None` hides the cause from the traceback, the context is still there
    found = interrupt_in_chain(info.value)
    assert found is not None and found.signum == signal.SIGINT
    assert interrupt_in_chain(ValueError("plain")) is None


def test_interrupted_line() -> None:
    exc = Interrupted(signal.SIGINT)
    assert interrupted_line(exc, []) == "dynarm: interrupted (SIGINT); nothing written"
    exc.at_time = 1.2344
    add_note(exc, "partial log kept: d/sim.partial.mcap (1235 steps)")
    assert exception_notes(exc) == ["partial log kept: d/sim.partial.mcap (1235 steps)"]
    written = [Committed(Path(f"d/{n}"), False) for n in "abcde"]
    written.append(Committed(Path("d/sim.partial.mcap"), True))
    assert interrupted_line(exc, written) == (
        "dynarm: interrupted (SIGINT) at t = 1.234 s; partial log kept: d/sim.partial.mcap "
        "(1235 steps); complete files written before it: d/a, d/b, d/c and 2 more"
    )


def test_next_write_removes_temporary_files_of_dead_processes(tmp_path: Path) -> None:
    """Item 4: a SIGKILLed run's `.sim.mcap.<pid>.<rand>.tmp` stayed for good."""
    import os

    gone = dead_pid()
    stale_file = tmp_path / f".sim.mcap.{gone}.0123abcd.tmp"
    stale_file.write_bytes(b"\0" * 100)
    stale_dir = tmp_path / f".run.bag.{gone}.89abcdef.tmp"  # a ROS 2 bag's temporary folder
    (stale_dir / "run.bag").mkdir(parents=True)
    live = tmp_path / f".summary.json.{os.getpid()}.00ff00ff.tmp"  # a running writer's
    live.write_text("{}")
    other = tmp_path / ".notes.tmp"  # not a dynarm temporary name
    other.write_text("x")
    with atomic_write(tmp_path / "out.txt") as tmp:
        tmp.write_text("done")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([live.name, other.name, "out.txt"])
    assert remove_stale_temps(tmp_path) == []


def test_atomic_write_interrupted_leaves_nothing(tmp_path: Path) -> None:
    target = tmp_path / "summary.json"
    target.write_text("old")
    with (
        recorded_outputs() as written,
        pytest.raises(Interrupted),
        handle_signals(),
        atomic_write(target) as tmp,
    ):
        tmp.write_text("half")
        signal.raise_signal(signal.SIGTERM)
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]
    assert target.read_text() == "old" and written == []


def test_atomic_write_interrupted_in_its_rename_commits(tmp_path: Path) -> None:
    """A signal held by the rename takes effect after it: the file is complete and recorded."""
    target = tmp_path / "out.txt"
    with (
        recorded_outputs() as written,
        pytest.raises(Interrupted),
        handle_signals(),
        deferred_signals(),
        atomic_write(target) as tmp,
    ):
        tmp.write_text("complete")
        signal.raise_signal(signal.SIGINT)
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]
    assert target.read_text() == "complete"
    assert written == [Committed(target, False)]


def test_writer_interrupted_before_its_first_step_keeps_nothing(tmp_path: Path) -> None:
    meta = make_meta(4, 2, kind="sim")
    with (
        pytest.raises(Interrupted) as info,
        handle_signals(),
        McapLogWriter(tmp_path / "sim.mcap", meta, keep_partial=True),
    ):
        signal.raise_signal(signal.SIGINT)
    assert list(tmp_path.iterdir()) == []
    assert exception_notes(info.value) == [] and info.value.at_time is None


def test_writer_interrupted_between_steps_keeps_a_named_partial(tmp_path: Path) -> None:
    meta = make_meta(4, 2, kind="sim")
    records = make_records(meta, 10, seed=3, sim=True)
    path = tmp_path / "sim.mcap"
    with (
        pytest.raises(Interrupted) as info,
        handle_signals(),
        McapLogWriter(path, meta, keep_partial=True) as log,
    ):
        for k, rec in enumerate(records):
            if k == 6:
                signal.raise_signal(signal.SIGTERM)
            log.write_step(rec)
    partial = partial_log_path(path)
    assert partial == tmp_path / "sim.partial.mcap"
    assert list(tmp_path.iterdir()) == [partial]
    assert info.value.at_time == records[5].t
    assert exception_notes(info.value) == [f"partial log kept: {partial} (6 steps)"]
    read = read_log(partial)
    assert not read.complete and read.n_steps == 6 and read.error == "Interrupted: SIGTERM"


def test_an_interrupt_lost_inside_a_library_error_still_ends_as_interrupted(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """A C extension can turn the Interrupted into another error (matplotlib: "ValueError:
    Invalid affine transformation matrix") with no trace of it: the signal still decides."""
    from dynarm_cli.cli import main as cli_main

    def run(_argv: object) -> int:
        # cleared below us, as C code clears a pending exception
        with contextlib.suppress(BaseException):
            signal.raise_signal(signal.SIGINT)
        raise ValueError("Invalid affine transformation matrix")

    monkeypatch.setattr(cli_main, "_run", run)
    assert cli_main.main([]) == 130
    assert capsys.readouterr().err.startswith("dynarm: interrupted (SIGINT)")


def test_a_signal_in_a_ctypes_callback_frame_is_delivered_once_out_of_it() -> None:
    """llvmlite calls Python back through ctypes while numba compiles, and ctypes drops an
    exception raised there: the handler holds the signal in such a frame and raises it within
    REDELIVERY_PERIOD of leaving it (before: the Ctrl-C was lost and the run went on)."""
    import os
    import signal as signal_module
    import sys
    import time as time_module

    from dynarm_cli import interrupts

    namespace: dict[str, object] = {"sys": sys}
    fake = os.path.join(os.sep, "site-packages", "llvmlite", "binding", "fake.py")
    exec(compile("frame = sys._getframe()", fake, "exec"), namespace)  # a frame "in llvmlite"
    frame = namespace["frame"]
    with interrupts.handle_signals():
        try:
            interrupts._on_signal(signal_module.SIGINT, frame)  # type: ignore[arg-type]
        except interrupts.Interrupted:
            pytest.fail("raised inside the callback frame, where ctypes drops it")
        assert interrupts._STATE.held == signal_module.SIGINT
        with pytest.raises(interrupts.Interrupted) as caught:
            deadline = time_module.monotonic() + 2.0
            while time_module.monotonic() < deadline:  # out of the callback frame: delivered
                time_module.sleep(0.005)
    assert caught.value.signum == signal_module.SIGINT
    assert signal_module.getsignal(signal_module.SIGALRM) in (signal_module.SIG_DFL, None)
    assert interrupts._STATE.held is None


def test_a_signal_still_held_when_the_work_ends_is_reported(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """A signal held in a callback frame whose command ends within REDELIVERY_PERIOD was never
    raised: the CLI still reports the stop (before: exit 0, the signal lost)."""
    import os
    import sys

    from dynarm_cli import interrupts
    from dynarm_cli.cli import main as cli_main

    namespace: dict[str, object] = {"sys": sys}
    fake = os.path.join(os.sep, "site-packages", "llvmlite", "binding", "fake.py")
    exec(compile("frame = sys._getframe()", fake, "exec"), namespace)  # a frame "in llvmlite"

    def run(_argv: list[str] | None) -> int:
        interrupts._on_signal(signal.SIGINT, namespace["frame"])  # type: ignore[arg-type]
        assert interrupts._STATE.held == signal.SIGINT and interrupts._STATE.raised is None
        assert received_signal() == signal.SIGINT
        return 0  # the work ends before the re-delivery

    monkeypatch.setattr(cli_main, "_run", run)
    assert cli_main.main([]) == 130
    assert capsys.readouterr().err.startswith("dynarm: interrupted (SIGINT)")
    assert interrupts._STATE.held is None


def test_qpsolvers_is_imported_with_signals_held() -> None:
    """A SIGTERM landing while qpsolvers loads its backends (proxsuite's nanobind enums abort
    the process on an exception raised there) takes effect after the import, whole."""
    code = """
import builtins, signal, sys
from dynarm_cli.interrupts import Interrupted, handle_signals
original, fired = builtins.__import__, []
def hook(name, *args, **kwargs):
    if name.startswith("proxsuite") and not fired:
        fired.append(name)
        signal.raise_signal(signal.SIGTERM)
    return original(name, *args, **kwargs)
builtins.__import__ = hook
try:
    with handle_signals():
        import dynarm_cli.control.qp_import
    print("no signal")
except Interrupted as exc:
    print(exc.signal_name, bool(fired), "proxsuite" in sys.modules, "qpsolvers" in sys.modules)
"""
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert done.stdout.split() == ["SIGTERM", "True", "True", "True"], done.stderr
