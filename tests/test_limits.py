"""Resource limits (issue 12): the run's size checked before anything is allocated, the YAML size
bound answered quickly."""

from __future__ import annotations

import re
import time
from pathlib import Path
from typing import Any

import pytest
import yaml

from dynarm_cli.cli.main import main
from dynarm_cli.errors import RunTooLargeError, ScenarioError
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.pipeline.limits import BYTES_PER_VALUE_IN_MEMORY, check_run_size, run_size
from dynarm_cli.pipeline.plan import prepare_plan
from dynarm_cli.scenario import default_scenario, load_scenario
from tests.conftest import ROOT

DEFAULT_TEXT = (ROOT / "dynarm_cli" / "data" / "default_scenario.yaml").read_text()


def scenario_file(tmp_path: Path, **changes: Any) -> Path:
    """The default scenario with ``changes`` (``task__hold_after=...``) as a file in tmp_path."""
    data = yaml.safe_load(DEFAULT_TEXT)
    for key, value in changes.items():
        node = data
        *parents, last = key.split("__")
        for part in parents:
            node = node.setdefault(part, {})
        node[last] = value
    path = tmp_path / "big.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(args)
    out = capsys.readouterr()
    return code, out.out, out.err


def test_run_size_of_the_default_scenario(dynarm3: RobotModel) -> None:
    size = run_size(default_scenario())
    assert size.steps == 1001  # 1 s at 1 kHz, both ends
    # 14 joint vectors (state, targets, ID, measured, true, commanded, applied), 3 rotor vectors,
    # 7 end-effector vectors (true and measured), 5 scalars (solve time, residual, status,
    # flagged, limits), time
    assert size.values_per_step == 14 * dynarm3.nq + 3 * dynarm3.nr + 7 * 3 + 5 + 1
    assert size.memory_bytes == 1001 * size.values_per_step * BYTES_PER_VALUE_IN_MEMORY
    assert 8 * size.values_per_step * 1001 < size.log_bytes < 3 * 8 * size.values_per_step * 1001


def test_the_log_estimate_bounds_the_written_log(tmp_path: Path) -> None:
    """The estimate is of the uncompressed log: above the zstd file, within 10 x of it."""
    out = tmp_path / "plan"
    assert main(["plan", "-o", str(out)]) == 0
    written = (out / "plan.mcap").stat().st_size
    estimate = run_size(default_scenario()).log_bytes
    assert written < estimate < 10 * written


def test_a_long_run_is_refused_with_its_estimate(tmp_path: Path) -> None:
    """Defect: ``duration: 1.0e4`` grew past 2.4 GB before a MemoryError."""
    s = load_scenario(scenario_file(tmp_path, task__hold_after=3599.0))
    with pytest.raises(
        RunTooLargeError,
        match=r"^\S+big\.yaml: run too large: 3600001 steps \(3600 s at 1000 Hz\) x 204 values "
        r"need about 54\.7 GiB of memory and a log of about \d+\.\d GiB before compression "
        r"\(allowed: at most limits\.max_memory_mib = 4096 MiB; raise it, shorten the task or "
        r"lower rate_hz\)$",
    ):
        check_run_size(s)
    with pytest.raises(RunTooLargeError, match="run too large"):
        prepare_plan(s)  # the pipeline's check of its inputs refuses it too


def test_the_bound_is_configurable(tmp_path: Path) -> None:
    roomy = load_scenario(scenario_file(tmp_path, task__hold_after=249.0, limits={}))
    assert check_run_size(roomy).steps == 250_001  # 250 s at 1 kHz: 3.8 GiB, under 4 GiB
    tight = load_scenario(scenario_file(tmp_path, limits={"max_memory_mib": 1}))
    with pytest.raises(RunTooLargeError, match=r"15\.6 MiB of memory .* = 1 MiB;"):
        check_run_size(tight)
    raised = load_scenario(
        scenario_file(tmp_path, task__hold_after=3599.0, limits={"max_memory_mib": 60_000})
    )
    assert check_run_size(raised).steps == 3_600_001


@pytest.mark.parametrize("command", ["plan", "simulate"])
def test_cli_refuses_a_long_run_at_once(
    command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = scenario_file(tmp_path, task__hold_after=3000.0)
    out = tmp_path / "out"
    start = time.perf_counter()
    code, stdout, err = run([command, str(path), "-o", str(out)], capsys)
    assert time.perf_counter() - start < 10.0
    assert code == 2 and stdout == ""
    assert re.fullmatch(
        rf"dynarm: error: {re.escape(str(path))}: run too large: 3001001 steps \(3001 s at 1000 Hz"
        r"\) x 204 values need about 45\.6 GiB of memory .* lower rate_hz\)\n",
        err,
    ), err
    assert not out.exists()


def test_cli_duration_and_rate_bounds(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Defects: 1e6 s ended in 'Unable to allocate 7.45 GiB', 1e-9 Hz in a ValueError."""
    for changes, message in (
        (
            {"task__duration": 1.0e6},
            "task: lasts 1e+06 s (motion 1e+06 s + hold_after 0 s) (allowed: at most 3600 s in all)",
        ),
        ({"rate_hz": 1.0e-9}, "rate_hz: must be >= 10, got 1e-09"),
        ({"rate_hz": 0.001}, "rate_hz: must be >= 10, got 0.001"),
    ):
        path = scenario_file(tmp_path, **changes)
        code, _, err = run(["plan", str(path), "-o", str(tmp_path / "out")], capsys)
        assert code == 2
        assert err == f"dynarm: error: {path}: {message}\n"


def test_a_sweep_checks_every_point_before_starting(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sweep = tmp_path / "long.yaml"
    sweep.write_text(
        "name: long\n"
        f"base: {ROOT / 'scenarios' / 'fig5_case_C.yaml'}\n"
        "mode: plan\n"
        "axes:\n"
        "  task.hold_after: {grid: [0.0, 3000.0]}\n"
    )
    out = tmp_path / "out"
    code, _, err = run(["sweep", str(sweep), "-o", str(out), "--workers", "1"], capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "run too large: 3001001 steps" in lines[0], err
    assert not (out / "points").exists()


def test_a_55_mb_yaml_file_is_answered_quickly(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Defect: a 55 MB YAML file got no answer within 120 s."""
    path = tmp_path / "huge.yaml"
    with path.open("w") as f:
        f.write(DEFAULT_TEXT)
        f.write(("#" + "y" * 99 + "\n") * 550_000)
    assert path.stat().st_size > 55_000_000
    for args in (["plan", str(path)], ["sweep", str(path)]):
        start = time.perf_counter()
        code, _, err = run([*args, "-o", str(tmp_path / "out")], capsys)
        assert time.perf_counter() - start < 5.0
        assert code == 2
        assert err == (
            f"dynarm: error: {path}: file is larger than the 4 MiB limit of a config file "
            f"(allowed: a {'scenario' if args[0] == 'plan' else 'sweep'} YAML file of at most "
            "4194304 bytes)\n"
        ), err
    with pytest.raises(ScenarioError, match=r"larger than the 4 MiB limit"):
        load_scenario(path)


def test_the_log_estimate_counts_the_tf_channels(tmp_path: Path) -> None:
    """/tf and the thrust markers at log.tf_rate_hz: none at 0, 101 drawn steps at 100 Hz (the
    default), every step at rate_hz or above; the difference is the written files' too."""
    sizes = {}
    written = {}
    for rate in (0.0, 100.0, 1000.0, 5000.0):
        path = scenario_file(tmp_path, log__tf_rate_hz=rate)
        sizes[rate] = run_size(load_scenario(path)).log_bytes
        if rate in (0.0, 1000.0):
            out = tmp_path / f"plan{rate:g}"
            assert main(["plan", str(path), "-o", str(out)]) == 0
            written[rate] = (out / "plan.mcap").stat().st_size
    per_tf_step = (sizes[1000.0] - sizes[0.0]) / 1001
    assert sizes[100.0] - sizes[0.0] == pytest.approx(101 * per_tf_step)
    assert sizes[5000.0] == sizes[1000.0]
    assert 1000 < per_tf_step < 3000  # dynarm3: 12 movable joints, 3 rotors [bytes]
    assert written[0.0] < sizes[0.0] and written[1000.0] < sizes[1000.0]
