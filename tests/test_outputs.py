"""Output paths (issue 12): every problem is one line, exit 2, checked before any work; a write
error (full disk, read-only file system) names the file and leaves nothing half-written."""

from __future__ import annotations

import errno
import os
from pathlib import Path
from typing import Any

import pytest

from dynarm_cli.cli.main import main
from dynarm_cli.errors import OutputPathError, OutputWriteError
from dynarm_cli.log import atomic_write
from dynarm_cli.log import mcap_writer as mcap_writer_module
from dynarm_cli.pipeline.outputs import check_output
from dynarm_cli.resources import builtin_robot_file
from tests.conftest import ROOT

DIR_ALLOWED = r"\(allowed: an existing writable directory, or a new path under one\)$"
FILE_ALLOWED = (
    r"\(allowed: a regular file, which is replaced, or a new file in a writable directory\)$"
)
#: A path that cannot be written even as root: nothing can be created in /proc.
UNWRITABLE = "/proc/dynarm-test-out"


def run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(args)
    out = capsys.readouterr()
    return code, out.out, out.err


def listing(root: Path) -> set[str]:
    """Every path under ``root`` (relative), temporary files included."""
    return {p.relative_to(root).as_posix() for p in root.rglob("*")}


# ----------------------------------------------------------------------------------------------
# the library check
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("make", "kind", "pattern"),
    [
        (lambda d: d / "afile", "dir", r"afile: is a file, not a directory " + DIR_ALLOWED),
        (
            lambda d: Path("/dev/null"),
            "dir",
            r"^/dev/null: is a character device, not a directory " + DIR_ALLOWED,
        ),
        (
            lambda d: Path(UNWRITABLE),
            "dir",
            r"^/proc/dynarm-test-out: cannot create files in /proc: .+ \(E[A-Z]+\) " + DIR_ALLOWED,
        ),
        (
            lambda d: Path(UNWRITABLE) / "deeper" / "still",
            "dir",
            r"^/proc/dynarm-test-out/deeper/still: cannot create files in /proc: ",
        ),
        (
            lambda d: d / "afile" / "sub",
            "dir",
            r"afile/sub: \S+afile is a file, not a directory " + DIR_ALLOWED,
        ),
        (lambda d: d, "file", r": is a directory, not a file " + FILE_ALLOWED),
        (
            lambda d: Path("/dev/null"),
            "file",
            r"^/dev/null: is a character device, not a regular file " + FILE_ALLOWED,
        ),
        (
            lambda d: Path(UNWRITABLE + ".csv"),
            "file",
            r"^/proc/dynarm-test-out\.csv: cannot create files in /proc: ",
        ),
        (lambda d: d / "afile" / "x.csv", "file", r"afile/x\.csv: \S+afile is a file, not a dir"),
        (
            lambda d: d / "adir",
            "new_dir",
            r"adir: exists \(allowed: a path that does not exist yet, in a writable directory\)$",
        ),
    ],
    ids=[
        "dir-is-file",
        "dir-devnull",
        "dir-proc",
        "dir-proc-deep",
        "dir-under-file",
        "file-is-dir",
        "file-devnull",
        "file-proc",
        "file-under-file",
        "new-dir-exists",
    ],
)
def test_check_output_rejects(tmp_path: Path, make: Any, kind: Any, pattern: str) -> None:
    (tmp_path / "afile").write_text("keep")
    (tmp_path / "adir").mkdir()
    before = listing(tmp_path)
    with pytest.raises(OutputPathError, match=pattern) as info:
        check_output(make(tmp_path), kind)
    assert "\n" not in str(info.value)
    assert listing(tmp_path) == before  # nothing created, not even the probe
    assert (tmp_path / "afile").read_text() == "keep"


def test_check_output_accepts(tmp_path: Path) -> None:
    (tmp_path / "afile").write_text("old")
    assert check_output(tmp_path, "dir") == tmp_path
    assert check_output(tmp_path / "new" / "deeper", "dir") == tmp_path / "new" / "deeper"
    assert check_output(tmp_path / "afile", "file") == tmp_path / "afile"  # replaced later
    assert check_output(tmp_path / "new" / "x.csv", "file") == tmp_path / "new" / "x.csv"
    assert check_output(tmp_path / "bag", "new_dir") == tmp_path / "bag"
    assert listing(tmp_path) == {"afile"}  # the check creates nothing


# ----------------------------------------------------------------------------------------------
# every command with an output: one line, exit 2, before any work
# ----------------------------------------------------------------------------------------------

URDF = builtin_robot_file("dynarm3")
assert URDF is not None
SWEEP = ROOT / "scenarios" / "sweeps" / "ci_sweep.yaml"

#: Command line of every command that writes, with ``OUT`` where its output path goes, and the
#: kind of output it writes.
COMMANDS: dict[str, tuple[list[str], str]] = {
    "plan": (["plan", "-o", "OUT"], "dir"),
    "simulate": (["simulate", "-o", "OUT"], "dir"),
    "run": (["run", str(ROOT / "scenarios" / "fig5_case_C.yaml"), "-o", "OUT"], "dir"),
    "report": (["report", "missing.mcap", "-o", "OUT"], "dir"),
    "analyze": (["analyze", "missing.bag", "-o", "OUT"], "dir"),
    "sweep": (["sweep", str(SWEEP), "-o", "OUT"], "dir"),
    "tune": (["tune", "-o", "OUT"], "dir"),
    "init": (["init", "OUT"], "dir"),
    "robot-import": (["robot", "import", str(URDF.parent / "dynarm3.urdf"), "-o", "OUT"], "file"),
}


def _bad_paths(tmp_path: Path, kind: str) -> dict[str, tuple[str, str]]:
    """Bad output paths of ``kind`` -> (path, expected message after the path)."""
    (tmp_path / "afile").write_text("keep")
    allowed = DIR_ALLOWED if kind == "dir" else FILE_ALLOWED
    what = "directory" if kind == "dir" else "regular file"
    cases = {
        "devnull": ("/dev/null", rf"is a character device, not a {what} " + allowed),
        "proc": (UNWRITABLE, r"cannot create files in /proc: .+ \(E[A-Z]+\) " + allowed),
        "under-file": (str(tmp_path / "afile" / "sub"), r"\S+afile is a file, not a directory "),
    }
    if kind == "dir":
        cases["existing-file"] = (str(tmp_path / "afile"), r"is a file, not a directory " + allowed)
    else:
        cases["directory"] = (str(tmp_path), r"is a directory, not a file " + allowed)
    return cases


@pytest.mark.parametrize("command", sorted(COMMANDS))
@pytest.mark.parametrize("case", ["devnull", "proc", "under-file", "existing-file-or-dir"])
def test_every_command_rejects_bad_output_before_work(
    command: str,
    case: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Defect: each of these exited 1 with a FileExistsError / FileNotFoundError traceback."""
    args, kind = COMMANDS[command]
    cases = _bad_paths(tmp_path, kind)
    key = case if case in cases else ("existing-file" if kind == "dir" else "directory")
    path, expected = cases[key]
    # the work itself must not start: any of these being called fails the test
    import dynarm_cli.pipeline.runs as runs_module
    import dynarm_cli.pipeline.suite as suite_module
    import dynarm_cli.sweep as sweep_module
    import dynarm_cli.sweep.tune as tune_module

    def no_work(*_a: object, **_k: object) -> None:
        raise AssertionError("the work started before the output path was checked")

    for module, name in (
        (runs_module, "plan_to_files"),
        (runs_module, "simulate_to_files"),
        (suite_module, "run_suite"),
        (sweep_module, "run_sweep"),
        (tune_module, "tune"),
    ):
        monkeypatch.setattr(module, name, no_work)
    monkeypatch.chdir(tmp_path)
    before = listing(tmp_path)
    code, out, err = run([path if a == "OUT" else a for a in args], capsys)
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"dynarm: error: {path}: ")
    import re

    assert re.search(expected, lines[0]), lines[0]
    assert "Traceback" not in err and out == ""
    assert listing(tmp_path) == before


@pytest.mark.parametrize("fmt", ["csv", "parquet", "rosbag1"])
def test_export_to_directory_or_device_is_one_line(
    fmt: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], plan_log: Path
) -> None:
    """Defect: ``export -o DIR`` ended in an IsADirectoryError traceback."""
    for target, message in (
        (tmp_path, "is a directory, not a file"),
        (Path("/dev/null"), "is a character device, not a regular file"),
        (
            Path(UNWRITABLE + ".out"),
            "cannot create files in /proc: No such file or directory (ENOENT)",
        ),
    ):
        code, _, err = run(["export", str(plan_log), "--format", fmt, "-o", str(target)], capsys)
        assert code == 2
        assert err == f"dynarm: error: {target}: {message} " + (
            "(allowed: a regular file, which is replaced, or a new file in a writable directory)\n"
        )
    assert Path("/dev/null").is_char_device()


def test_export_rosbag2_to_existing_path(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], plan_log: Path
) -> None:
    code, _, err = run(
        ["export", str(plan_log), "--format", "rosbag2", "-o", str(tmp_path)], capsys
    )
    assert code == 2
    assert err == (
        f"dynarm: error: {tmp_path}: exists "
        "(allowed: a path that does not exist yet, in a writable directory)\n"
    )


@pytest.fixture(scope="module")
def plan_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("plan")
    assert main(["plan", "-o", str(out)]) == 0
    return out / "plan.mcap"


# ----------------------------------------------------------------------------------------------
# write errors during the run
# ----------------------------------------------------------------------------------------------


class _FullDisk:
    """A binary file whose writes fail with ENOSPC once ``room`` bytes are written."""

    def __init__(self, path: Any, mode: str, room: int) -> None:
        self._file = open(path, mode)  # noqa: SIM115 - closed by close()
        self._room = room

    def write(self, data: bytes) -> int:
        self._room -= len(data)
        if self._room < 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return self._file.write(data)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._file, name)


def _fill_disk_after(monkeypatch: pytest.MonkeyPatch, room: int) -> None:
    """Make the MCAP writer's file run out of space after ``room`` bytes."""
    monkeypatch.setattr(
        mcap_writer_module, "open", lambda p, m: _FullDisk(p, m, room), raising=False
    )


@pytest.mark.parametrize("command", ["plan", "simulate"])
def test_full_disk_during_the_run_is_one_line_and_leaves_nothing(
    command: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Defect: an OSError ENOSPC in the log writer was a traceback."""
    _fill_disk_after(monkeypatch, 200_000)
    out = tmp_path / "out"
    code, _, err = run([command, "-o", str(out)], capsys)
    name = "plan.mcap" if command == "plan" else "sim.mcap"
    assert code == 2
    assert err == (
        f"dynarm: error: {out / name}: cannot be written: No space left on device (ENOSPC); "
        "nothing was written to it\n"
    )
    assert listing(out) == set()  # no log, no summary, no temporary file


def test_full_disk_keeps_the_earlier_run_and_its_summary(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Defect: a failed simulation re-summarised the sim.mcap an earlier run had left."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "sim.mcap").write_bytes(b"earlier run")
    (out / "summary.json").write_text("earlier summary")
    _fill_disk_after(monkeypatch, 200_000)
    code, _, err = run(["simulate", "-o", str(out)], capsys)
    assert code == 2 and "No space left on device (ENOSPC)" in err
    assert listing(out) == {"sim.mcap", "summary.json"}
    assert (out / "sim.mcap").read_bytes() == b"earlier run"
    assert (out / "summary.json").read_text() == "earlier summary"


@pytest.mark.parametrize(
    ("code", "reason"),
    [
        (errno.ENOSPC, r"No space left on device \(ENOSPC\)"),
        (errno.EROFS, r"Read-only file system \(EROFS\)"),
        (errno.EDQUOT, r"Disk quota exceeded \(EDQUOT\)"),
    ],
)
def test_atomic_write_error_names_the_target(tmp_path: Path, code: int, reason: str) -> None:
    target = tmp_path / "summary.json"
    target.write_text("old")
    message = rf"^{tmp_path}/summary\.json: cannot be written: {reason}; nothing was written to it$"
    with pytest.raises(OutputWriteError, match=message), atomic_write(target) as tmp:
        tmp.write_text("half")
        raise OSError(code, os.strerror(code))
    assert target.read_text() == "old"
    assert listing(tmp_path) == {"summary.json"}


def test_atomic_write_other_errors_propagate(tmp_path: Path) -> None:
    """A bug in the body (not a write error) keeps its own type and traceback."""
    with pytest.raises(ValueError, match="a bug"), atomic_write(tmp_path / "x.txt"):
        raise ValueError("a bug")
    with pytest.raises(FileNotFoundError), atomic_write(tmp_path / "y.txt"):
        open(tmp_path / "missing-input")  # noqa: SIM115 - reading an input, not the output
    assert listing(tmp_path) == set()


def test_atomic_write_unwritable_folder(tmp_path: Path) -> None:
    (tmp_path / "afile").write_text("")
    message = r"afile/x\.json: cannot be written: Not a directory \(ENOTDIR\)"
    with (
        pytest.raises(OutputWriteError, match=message),
        atomic_write(tmp_path / "afile" / "x.json"),
    ):
        pass  # pragma: no cover - never entered


def test_atomic_write_never_replaces_a_device_or_folder(tmp_path: Path) -> None:
    """Defect: ``export LOG -o /dev/null`` exited 0 and, run as root, replaced /dev/null by a
    regular file (the temporary file was renamed onto it). A named pipe stands in for the device
    here."""
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    folder = tmp_path / "folder"
    folder.mkdir()
    for target in (fifo, folder):
        with (
            pytest.raises(
                OutputPathError,
                match=rf"^{target}: exists and is not a regular file "
                r"\(allowed: a regular file, which is replaced\)$",
            ),
            atomic_write(target),
        ):
            pass  # pragma: no cover - never entered
    assert fifo.is_fifo() and folder.is_dir()
    assert listing(tmp_path) == {"pipe", "folder"}
