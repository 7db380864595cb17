"""``dynarm sweep`` as a CI gate: exit codes 0/1/2/3, JUnit and Markdown reports, baselines,
determinism, and the shipped gate sweep against its deliberately regressed twin."""

from __future__ import annotations

import math
from pathlib import Path

import pyarrow.parquet as pq
import pytest
import yaml
from junitparser import Error, Failure, JUnitXml

from dynarm_cli.cli.main import main
from dynarm_cli.sweep import load_sweep
from dynarm_cli.sweep.table import is_timing_column

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "gate"
GATE = ROOT / "scenarios" / "sweeps" / "ci_gate.yaml"
TWIN = DATA / "ci_gate_regressed.yaml"
BASELINE = DATA / "ci_gate_baseline"
FIG5 = ROOT / "scenarios" / "fig5_case_C.yaml"
EXPECTATIONS = 10  # entries of ci_gate.yaml's expect: block
POINTS = 4


def _run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(args)
    out = capsys.readouterr()
    return code, out.out, out.err


def _gate(sweep: Path, out: Path, *extra: str) -> list[str]:
    return [
        "sweep",
        str(sweep),
        "-o",
        str(out / "run"),
        "--workers",
        "2",
        "--no-report",
        "--junit",
        str(out / "junit.xml"),
        "--summary-md",
        str(out / "summary.md"),
        *extra,
    ]


def _cases(path: Path) -> list[tuple[str, str, list[object]]]:
    xml = JUnitXml.fromfile(str(path))
    return [(case.classname, case.name, list(case.result)) for suite in xml for case in suite]


@pytest.fixture(scope="module")
def passed(tmp_path_factory: pytest.TempPathFactory) -> tuple[int, str, Path]:
    out = tmp_path_factory.mktemp("gate")
    code = main(_gate(GATE, out, "--baseline", str(BASELINE)))
    return code, "", out


def test_the_shipped_gate_passes_against_its_baseline(passed: tuple[int, str, Path]) -> None:
    code, _, out = passed
    assert code == 0
    xml = JUnitXml.fromfile(str(out / "junit.xml"))
    (suite,) = list(xml)
    assert suite.name == "ci_gate"
    assert (suite.tests, suite.failures, suite.errors) == (POINTS * (EXPECTATIONS + 1), 0, 0)
    cases = _cases(out / "junit.xml")
    assert all(not result for _, _, result in cases)
    names = {name for _, name, _ in cases}
    assert {
        "tracking.ee_pos_error_max <= 0.0025",
        "rotors.*.steps_at_max <= 0",
        "totals.solve_time_us.median <= 100",
        "baseline",
    } <= names
    assert len({classname for classname, _, _ in cases}) == POINTS  # one class per point
    md = (out / "summary.md").read_text()
    assert md.startswith("## ✅ dynarm sweep gate `ci_gate`: passed (exit code 0)")
    assert f"- expectation checks (point × expectation): {POINTS * EXPECTATIONS}, failed: 0" in md
    assert "### Worst margin of each expectation" in md and "### Failed" not in md


def test_the_same_sweep_twice_gives_bit_identical_metrics(
    passed: tuple[int, str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Determinism: every column but the timing ones is equal, bit for bit (1 worker vs 2)."""
    code, _, _ = _run(
        [
            "sweep",
            str(GATE),
            "-o",
            str(tmp_path),
            "--workers",
            "1",
            "--no-report",
            "--baseline",
            str(passed[2] / "run"),
            "--rtol",
            "0",
            "--atol",
            "0",
        ],
        capsys,
    )
    assert code == 0
    first = pq.read_table(passed[2] / "run" / "table.parquet").to_pylist()
    second = pq.read_table(tmp_path / "table.parquet").to_pylist()
    assert [r["point.id"] for r in first] == [r["point.id"] for r in second]
    compared = 0
    for a, b in zip(first, second, strict=True):
        assert set(a) == set(b)
        for column in a:
            if is_timing_column(column):
                continue
            x, y = a[column], b[column]
            if isinstance(x, float) and isinstance(y, float):
                assert x.hex() == y.hex() or (math.isnan(x) and math.isnan(y)), column
                compared += 1
            else:
                assert x == y, column
    assert compared > 200
    assert any(is_timing_column(c) for c in first[0])


def test_the_regressed_twin_is_the_gate_on_a_weaker_robot_and_controller() -> None:
    gate, twin = load_sweep(GATE), load_sweep(TWIN)
    assert twin.spec.axes == gate.spec.axes and twin.spec.overrides == gate.spec.overrides
    assert twin.spec.expect == gate.spec.expect and twin.spec.baseline == gate.spec.baseline
    nominal = yaml.safe_load(FIG5.read_text())
    regressed = yaml.safe_load((DATA / "fig5_regressed.yaml").read_text())
    assert regressed["sim"].pop("joint_pd") == {"kp": 20.0, "kd": 0.6}
    assert nominal["sim"].pop("joint_pd") == {"kp": 100.0, "kd": 3.0}
    for key in ("name", "robot"):
        regressed.pop(key), nominal.pop(key)
    assert regressed == nominal
    robot = yaml.safe_load((DATA / "dynarm3_low_thrust.yaml").read_text())
    assert {r["thrust_max"] for r in robot["rotors"]} == {25}


def test_the_regressed_twin_fails_naming_point_metric_bound_and_value(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = _run(_gate(TWIN, tmp_path), capsys)
    assert code == 1, err
    assert err == ""
    fails = [line.strip() for line in out.splitlines() if line.strip().startswith("FAIL ")]
    thrust = [f for f in fails if "rotors.thrust3.steps_at_max = " in f]
    assert thrust and thrust[0].startswith(
        "FAIL point #0 9861b24020e2 (id.case=B, task.duration=0.8): "
    )
    assert "(bound <= 0, exceeded by " in thrust[0]
    joint = [f for f in fails if "tracking.skeleton_q_error_max = 0.00" in f]
    assert joint and all("(bound <= 0.0025, exceeded by " in f for f in joint)
    assert "gate failed: 40 expectation checks, " in out
    failures = [(c, n, r) for c, n, r in _cases(tmp_path / "junit.xml") if r]
    assert failures and all(isinstance(r[0], Failure) for _, _, r in failures)
    messages = [r[0].message for _, _, r in failures]  # type: ignore[attr-defined]
    assert any(
        m.startswith(
            "point #0 9861b24020e2 (id.case=B, task.duration=0.8): "
            "tracking.skeleton_q_error_max = 0.00"
        )
        and "(bound <= 0.0025, exceeded by" in m
        for m in messages
    )
    assert {n for _, n, _ in failures} >= {
        "rotors.*.steps_at_max <= 0",
        "saturation.thrust.applied <= 0",
        "tracking.skeleton_q_error_max <= 0.0025",
    }
    md = (tmp_path / "summary.md").read_text()
    assert md.startswith("## ❌ dynarm sweep gate `ci_gate_regressed`: failed (exit code 1)")
    assert (
        "| #0 9861b24020e2 (id.case=B, task.duration=0.8) | `rotors.*.steps_at_max` | "
        "`rotors.thrust3.steps_at_max` | " in md
    )
    assert "| value | bound | margin |" in md


def _plan_sweep(tmp_path: Path, extra: str = "", base: Path = FIG5) -> Path:
    path = tmp_path / "s.yaml"
    path.write_text(
        f"name: s\nbase: {base}\nmode: plan\nset: {{rate_hz: 100}}\n"
        f"axes: {{id.weights.thrust: [0.1, 1.0]}}\n{extra}"
    )
    return path


def test_a_changed_metric_fails_the_baseline_with_both_values(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sweep = _plan_sweep(tmp_path)
    record = tmp_path / "baseline"
    code, out, _ = _run(
        [
            "sweep",
            str(sweep),
            "-o",
            str(tmp_path / "a"),
            "--workers",
            "1",
            "--no-report",
            "--baseline",
            str(record),
            "--update-baseline",
        ],
        capsys,
    )
    assert code == 0 and f"baseline written: {record / 'table.parquet'}" in out
    assert (record / "baseline.json").is_file()
    # the same sweep against it: exact
    args = [
        "sweep",
        str(sweep),
        "-o",
        str(tmp_path / "b"),
        "--workers",
        "1",
        "--no-report",
        "--baseline",
        str(record / "table.parquet"),
    ]
    assert _run(args, capsys)[0] == 0
    # a doctored baseline: one metric of one point 1 % lower
    table = pq.read_table(record / "table.parquet")
    rows = table.to_pylist()
    old = rows[1]["derived.max_thrust"]
    rows[1]["derived.max_thrust"] = old * 0.99
    pq.write_table(type(table).from_pylist(rows, schema=table.schema), record / "table.parquet")
    code, out, _ = _run(
        [*args, "--junit", str(tmp_path / "j.xml"), "--summary-md", str(tmp_path / "s.md")], capsys
    )
    assert code == 1
    line = next(x for x in out.splitlines() if "baseline:" in x and "FAIL" in x)
    assert (
        f"derived.max_thrust: {old * 0.99:.9g} -> {old:.9g} (+0.0101 relative; "
        "tolerance rtol 0, atol 0)" in line
    )
    assert line.strip().startswith(f"FAIL point #1 {rows[1]['point.id']} (id.weights.thrust=1.0)")
    (failed,) = [(n, r) for _, n, r in _cases(tmp_path / "j.xml") if r]
    assert failed[0] == "baseline" and "1 of " in failed[1][0].message  # type: ignore[attr-defined]
    assert "| `derived.max_thrust` |" in (tmp_path / "s.md").read_text()
    # a tolerance absorbs it: on the command line, or per metric in the sweep file
    assert _run([*args, "--rtol", "0.02"], capsys)[0] == 0
    tolerant = _plan_sweep(tmp_path, "baseline: {tolerances: {derived.*: {rtol: 0.02}}}\n")
    args[1] = str(tolerant)
    assert _run(args, capsys)[0] == 0


def test_scenario_expectations_hold_in_a_sweep_and_the_sweep_overrides_them(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = tmp_path / "scen.yaml"
    scenario.write_text(
        FIG5.read_text().replace(
            "robot: dynarm3",
            "robot: dynarm3\nexpect:\n"
            "  derived.max_thrust: {max: 1.0}\n  totals.max_residual: {max: 1.0e-6}",
        )
    )
    code, out, _ = _run(
        [
            "sweep",
            str(_plan_sweep(tmp_path, base=scenario)),
            "-o",
            str(tmp_path / "a"),
            "--workers",
            "1",
            "--no-report",
        ],
        capsys,
    )
    assert code == 1 and "derived.max_thrust = " in out and "(bound <= 1, exceeded by" in out
    sweep = _plan_sweep(tmp_path, "expect: {derived.max_thrust: {max: 100}}\n", base=scenario)
    code, out, _ = _run(
        ["sweep", str(sweep), "-o", str(tmp_path / "b"), "--workers", "1", "--no-report"], capsys
    )
    assert code == 0 and "gate passed: 4 expectation checks, 0 failed" in out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--update-baseline"], "Invalid value for --update-baseline: needs --baseline DIR|table"),
        (["--rtol", "0.1"], "Invalid value for --rtol: needs --baseline DIR|table.parquet"),
        (
            ["--baseline", "BASE", "--rtol", "-1"],
            "Invalid value for '--rtol': Input should be greater than or equal to 0",
        ),
        (["--baseline", "MISSING"], "MISSING/table.parquet: baseline not found (allowed: "),
        (["--junit", "/dev/null"], "/dev/null: is a character device, not a regular file"),
        (["--summary-md", "/proc/x.md"], "/proc/x.md: "),
    ],
)
def test_usage_and_input_errors_exit_2_before_anything_runs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    args = [
        a.replace("MISSING", str(tmp_path / "none")).replace("BASE", str(BASELINE)) for a in args
    ]
    message = message.replace("MISSING", str(tmp_path / "none"))
    code, _, err = _run(["sweep", str(GATE), "-o", str(tmp_path / "out"), *args], capsys)
    assert code == 2
    assert err.count("\n") == 1 and message in err, err
    assert not (tmp_path / "out" / "points").exists()


def test_an_unknown_metric_exits_2_listing_the_allowed_names(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sweep = _plan_sweep(tmp_path, "expect: {id.residual_max: {max: 1.0e-6}}\n")
    code, _, err = _run(["sweep", str(sweep), "-o", str(tmp_path / "out")], capsys)
    assert code == 2 and err.count("\n") == 1
    assert err.startswith(
        f"dynarm: error: {sweep}: expect.id.residual_max: unknown metric (allowed: "
    )
    assert "totals.{steps, duration, max_residual," in err and "rotors.<rotor>.{" in err
    sweep = _plan_sweep(tmp_path, "expect: {rotors.thrust7.steps_at_max: {max: 0}}\n")
    code, _, err = _run(["sweep", str(sweep), "-o", str(tmp_path / "out")], capsys)
    assert code == 2
    assert err == (
        f"dynarm: error: {sweep}: expect.rotors.thrust7.steps_at_max: unknown rotor "
        "'thrust7' (allowed: thrust1, thrust2, thrust3 or a pattern)\n"
    )
    sweep = _plan_sweep(tmp_path, "expect: {tracking.ee_pos_error_max: {max: 1}}\n")
    code, _, err = _run(["sweep", str(sweep), "-o", str(tmp_path / "out")], capsys)
    assert code == 2 and "expect.tracking.ee_pos_error_max: a plan has no tracking metrics" in err


def test_crashed_points_exit_3_with_junit_errors_and_no_new_baseline(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sweep = tmp_path / "crash.yaml"
    sweep.write_text(
        GATE.read_text()
        .replace("name: ci_gate", "name: crash")
        .replace("base: ../fig5_case_C.yaml", f"base: {FIG5}")
        .replace("  sim.step_hz: 500\n", "  sim.step_hz: 500\n  sim.max_ee_error: 1.0e-5\n")
    )
    code, out, _ = _run(
        _gate(sweep, tmp_path, "--baseline", str(tmp_path / "b"), "--update-baseline"), capsys
    )
    assert code == 3
    assert (
        "4 ok" not in out and "FAIL point #0 " in out and "crashed: SimulationDivergedError" in out
    )
    assert "baseline not written: 4 point(s) crashed" in out
    assert not (tmp_path / "b").exists()
    cases = _cases(tmp_path / "junit.xml")
    assert len(cases) == POINTS * EXPECTATIONS  # no "baseline" case: the baseline is rewritten
    assert all(isinstance(r[0], Error) for _, _, r in cases)
    assert cases[0][2][0].type == "SimulationDivergedError"  # type: ignore[attr-defined]
    md = (tmp_path / "summary.md").read_text()
    assert md.startswith("## 💥 dynarm sweep gate `crash`: incomplete (exit code 3)")
    assert "### Crashed points" in md


def test_a_sweep_without_expectations_keeps_its_exit_codes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, _ = _run(
        [
            "sweep",
            str(_plan_sweep(tmp_path)),
            "-o",
            str(tmp_path / "o"),
            "--workers",
            "1",
            "--no-report",
            "--junit",
            str(tmp_path / "j.xml"),
        ],
        capsys,
    )
    assert code == 0 and "gate" not in out.split("\n")[-2]
    assert [(n, r) for _, n, r in _cases(tmp_path / "j.xml")] == [("run", []), ("run", [])]


def test_plan_checks_the_expect_block_of_its_scenario(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    def scenario(expect: str) -> Path:
        path = tmp_path / "scen.yaml"
        text = FIG5.read_text().replace("rate_hz: 1000", "rate_hz: 100")
        path.write_text(text.replace("robot: dynarm3", f"robot: dynarm3\nexpect:\n{expect}"))
        return path

    held = scenario("  rotors.*.steps_at_max: {max: 0}\n  totals.max_residual: {max: 1.0e-6}\n")
    code, out, _ = _run(["plan", str(held), "-o", str(tmp_path / "a")], capsys)
    assert code == 0 and "expect: 2 expectations, 0 failed" in out
    broken = scenario("  derived.max_thrust: {max: 1.0}\n")
    code, out, _ = _run(["plan", str(broken), "-o", str(tmp_path / "b")], capsys)
    assert code == 1
    assert "FAIL derived.max_thrust = " in out and "(bound <= 1, exceeded by " in out
    assert (tmp_path / "b" / "summary.json").is_file()  # the run is kept: it ran, it is worse
    unknown = scenario("  tracking.ee_pos_error_max: {max: 1.0}\n")
    code, _, err = _run(["plan", str(unknown), "-o", str(tmp_path / "c")], capsys)
    assert code == 2 and not (tmp_path / "c").exists()
    assert err == (
        f"dynarm: error: {unknown}: expect.tracking.ee_pos_error_max: a plan has no tracking "
        "metrics (allowed: in a simulation: dynarm simulate, sweep mode: simulate; else a metric "
        "of joints, rotors, totals, saturation, derived)\n"
    )


def test_the_ci_examples_and_ci_run_run_the_gate_the_same_way() -> None:
    github = yaml.safe_load((ROOT / "docs" / "ci" / "github-actions.yml").read_text())
    (job,) = github["jobs"].values()
    assert job["env"]["NUMBA_CACHE_DIR"].endswith("/.cache/numba")
    steps = {s.get("name", s.get("uses")): s for s in job["steps"]}
    assert steps["Cache numba's compiled kernels"]["with"]["path"] == ".cache/numba"
    run = steps["Gate sweep"]["run"]
    upload = steps["Keep the reports"]
    assert upload["if"] == "always()" and "out/gate/report.html" in upload["with"]["path"]
    gitlab = yaml.safe_load((ROOT / "docs" / "ci" / "gitlab-ci.yml").read_text())["dynarm-gate"]
    assert ".cache/numba" in gitlab["cache"]["paths"]
    assert gitlab["artifacts"]["reports"]["junit"] == "out/gate/junit.xml"
    assert gitlab["artifacts"]["when"] == "always"
    ci_run = (ROOT / ".ci" / "run").read_text()
    for text in (run, gitlab["script"][-1], ci_run):
        for flag in ("dynarm sweep", "--baseline", "--junit", "--summary-md", "--workers 2"):
            assert flag in text, (flag, text)
    assert "scenarios/sweeps/ci_gate.yaml" in ci_run and "NUMBA_CACHE_DIR" in ci_run
