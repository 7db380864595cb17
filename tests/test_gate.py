"""The gate's parts: the metric catalogue, expectations, tolerances and baseline comparisons."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from dynarm_cli.errors import ScenarioError
from dynarm_cli.metrics.catalog import (
    MetricPatternError,
    expand_pattern,
    is_metric_name,
    metric_names,
    metric_templates,
    metric_value,
)
from dynarm_cli.metrics.expect import check_expectation, margin, resolve_expectations
from dynarm_cli.metrics.summary import read_summary
from dynarm_cli.scenario import Bound, load_scenario, parse_scenario, scenario_to_yaml
from dynarm_cli.sweep import SweepError, parse_sweep
from dynarm_cli.sweep.baseline import (
    BaselineError,
    BaselineTable,
    MetricChange,
    Tolerances,
    compare_point,
    read_baseline,
)
from dynarm_cli.sweep.spec import BaselineSpec, ToleranceSpec
from dynarm_cli.sweep.table import flatten

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "gate"
FIG5 = ROOT / "scenarios" / "fig5_case_C.yaml"
SUMMARY = read_summary(DATA / "sim_summary.json")
JOINTS = tuple(SUMMARY.joints)
ROTORS = tuple(SUMMARY.rotors)


def _expect(pattern: str, **bound: float) -> tuple:  # type: ignore[type-arg]
    return resolve_expectations(
        {pattern: Bound(**bound)},
        origin="x.yaml: expect",
        joints=JOINTS,
        rotors=ROTORS,
        error=ScenarioError,
    )


# --- the catalogue -------------------------------------------------------------------------


def test_every_numeric_leaf_of_a_summary_is_a_metric_and_nothing_else_is() -> None:
    flat = flatten(SUMMARY.to_json())
    numeric = {
        k
        for k, v in flat.items()
        if isinstance(v, (int, float))
        and not isinstance(v, bool)
        and not k.startswith(("summary_version", "totals.status_counts"))
    }
    names = set(metric_names(JOINTS, ROTORS))
    assert numeric <= names
    # the rest are the undefined (null) leaves of this run, or under a null section (an optional
    # section this run has not: reference_steps of a plan without a reference), and the derived
    nulls = {k for k, v in flat.items() if v is None}
    rest = {n for n in names - numeric if not n.startswith("derived.")}
    assert {n for n in rest if not any(n == k or n.startswith(k + ".") for k in nulls)} == set()
    for text in ("kind", "settings.solver", "complete", "summary_version", "tracking.state"):
        assert not is_metric_name(text)
    assert "totals.status_counts.unconstrained" not in names


def test_templates_name_joints_and_rotors_with_placeholders() -> None:
    templates = metric_templates()
    assert "rotors.<rotor>.steps_at_max" in templates
    assert "joints.<joint>.ratio_to_peak" in templates
    assert "tracking.ee_pos_error_max_xyz.2" in templates
    assert "derived.peak_skeleton_tau_ratio_rated" in templates
    assert len(set(templates)) == len(templates)


def test_wildcards_go_over_joint_and_rotor_names() -> None:
    assert expand_pattern("rotors.*.steps_at_max", JOINTS, ROTORS) == (
        "rotors.thrust1.steps_at_max",
        "rotors.thrust2.steps_at_max",
        "rotors.thrust3.steps_at_max",
    )
    assert expand_pattern("joints.joint?_pitch.ratio_to_peak", JOINTS, ROTORS) == tuple(
        f"joints.joint{i}_pitch.ratio_to_peak" for i in (1, 2, 3)
    )
    assert len(expand_pattern("joints.*.steps_over_peak", JOINTS, ROTORS)) == 12
    assert expand_pattern("totals.max_residual", JOINTS, ROTORS) == ("totals.max_residual",)


@pytest.mark.parametrize(
    ("pattern", "message"),
    [
        (
            "id.residual_max",
            r"^unknown metric \(allowed: joints\.<joint>\.\{peak_abs_tau, .*"
            r"totals\.\{steps, duration, max_residual, .*derived\.\{peak_skeleton_abs_tau",
        ),
        ("tracking.ee_pos_err_max", r"^unknown metric \(did you mean tracking\.ee_pos_error_max\?"),
        ("tracking.*", r"^wildcards go in the joint or rotor name only \(allowed: e\.g\. "),
        (
            "rotors.thrust9.steps_at_max",
            r"^unknown rotor 'thrust9' \(allowed: thrust1, thrust2, "
            r"thrust3 or a pattern\)",
        ),
        (
            "joints.gimbal*_yaw.peak_abs_tau",
            r"^matches no joint 'gimbal\*_yaw' \(allowed: "
            r"joint1_yaw, ",
        ),
        ("joints.*.bogus", r"^unknown metric"),
    ],
)
def test_names_that_are_no_metric_are_refused(pattern: str, message: str) -> None:
    with pytest.raises(MetricPatternError, match=message):
        expand_pattern(pattern, JOINTS, ROTORS)


def test_metric_values_are_read_off_the_typed_summary() -> None:
    assert metric_value(SUMMARY, "tracking.ee_pos_error_max") == SUMMARY.tracking.ee_pos_error_max  # type: ignore[union-attr]
    assert metric_value(SUMMARY, "rotors.thrust2.steps_at_max") == 0.0
    assert metric_value(SUMMARY, "derived.max_thrust") == SUMMARY.max_thrust_used()
    assert metric_value(SUMMARY, "tracking.ee_pos_error_max_xyz.1") == pytest.approx(
        SUMMARY.tracking.ee_pos_error_max_xyz[1]  # type: ignore[union-attr]
    )
    plan = dataclasses.replace(SUMMARY, tracking=None)
    assert metric_value(plan, "tracking.ee_pos_error_max") is None
    with pytest.raises(MetricPatternError, match="unknown metric 'kind'"):
        metric_value(SUMMARY, "kind")


# --- expectations --------------------------------------------------------------------------


def test_a_bound_is_checked_with_its_margin() -> None:
    value = SUMMARY.tracking.ee_pos_error_max  # type: ignore[union-attr]
    assert value is not None
    (held,) = _expect("tracking.ee_pos_error_max", max=0.002)
    check = check_expectation(held, SUMMARY)
    assert check.ok
    assert check.worst().margin == pytest.approx(0.002 - value, rel=1e-12)
    assert check.worst().relative_margin == pytest.approx((0.002 - value) / 0.002, rel=1e-12)
    (broken,) = _expect("tracking.ee_pos_error_max", max=0.001)
    check = check_expectation(broken, SUMMARY)
    assert not check.ok
    assert check.message() == (
        f"tracking.ee_pos_error_max = {value:.6g} (bound <= 0.001, exceeded by {value - 0.001:.3g})"
    )
    (floor,) = _expect("timing.real_time_factor", min=1e9)
    assert "(bound >= 1e+09, short by" in check_expectation(floor, SUMMARY).message()


def test_the_worst_metric_of_a_wildcard_is_named_and_the_others_counted() -> None:
    (e,) = _expect("rotors.*.max_thrust", max=20.0)
    check = check_expectation(e, SUMMARY)
    over = [r for r, u in SUMMARY.rotors.items() if (u.max_thrust or 0) > 20.0]
    assert len(check.failed()) == len(over) >= 2
    worst = max(over, key=lambda r: SUMMARY.rotors[r].max_thrust or 0.0)
    assert check.message().startswith(f"rotors.{worst}.max_thrust = ")
    assert check.message().endswith(f"; {len(over) - 1} more of rotors.*.max_thrust fail")


def test_margins_on_both_sides_and_on_zero() -> None:
    assert margin(Bound(min=1.0, max=3.0), 2.5) == (pytest.approx(0.5), pytest.approx(0.5 / 3))
    assert margin(Bound(min=1.0, max=3.0), 0.5) == (pytest.approx(-0.5), pytest.approx(-0.5))
    assert margin(Bound(max=0.0), 2.0) == (-2.0, None)


def test_an_undefined_metric_fails_its_expectation() -> None:
    (e,) = _expect("totals.first_flagged_t", max=1.0)
    check = check_expectation(e, SUMMARY)  # no flagged step: null
    assert not check.ok
    assert (
        check.message() == "totals.first_flagged_t is undefined (null in the summary; bound <= 1)"
    )


def test_a_plan_has_no_tracking_metrics() -> None:
    with pytest.raises(
        SweepError, match=r"^s\.yaml: expect\.tracking\.ee_pos_error_max: a plan has no tracking"
    ):
        resolve_expectations(
            {"tracking.ee_pos_error_max": Bound(max=1.0)},
            origin="s.yaml: expect",
            joints=JOINTS,
            rotors=ROTORS,
            mode="plan",
            error=SweepError,
        )


# --- the expect: block of scenario and sweep files -----------------------------------------


def _sweep(tmp_path: Path, extra: str) -> object:
    import yaml

    text = f"name: s\nbase: {FIG5}\naxes: {{task.duration: [1.0]}}\n{extra}"
    return parse_sweep(yaml.safe_load(text), "s.yaml", tmp_path)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (
            "expect: {id.residual_max: {max: 1.0e-6}}",
            r"^s\.yaml: expect\.id\.residual_max: unknown metric \(allowed: joints\.<joint>\.\{",
        ),
        (
            "expect: {totals.max_residual: {maximum: 1}}",
            r"^s\.yaml: expect\.totals\.max_residual\.maximum: unknown key \(allowed: min, max\)",
        ),
        (
            "expect: {totals.max_residual: {}}",
            r"^s\.yaml: expect\.totals\.max_residual: needs min or max",
        ),
        (
            "expect: {totals.max_residual: {min: 2, max: 1}}",
            r"^s\.yaml: expect\.totals\.max_residual: min 2 > max 1 \(allowed: min <= max\)",
        ),
        (
            "expect: {totals.max_residual: {max: yes}}",
            r"^s\.yaml: expect\.totals\.max_residual\.max: must be a number, got true",
        ),
        (
            "expect: {'tracking.*': {max: 1}}",
            r"^s\.yaml: expect\.'tracking\.\*': wildcards go in the joint or rotor name only",
        ),
        (
            "expect: {'a b': {max: 1}}",
            r"^s\.yaml: expect\.'a b': string 'a b' is not a dotted summary metric name",
        ),
        ("baseline: {rtol: -1}", r"^s\.yaml: baseline\.rtol: must be >= 0"),
        (
            "baseline: {tolerances: {'foo.*': {rtol: 1}}}",
            r"^s\.yaml: baseline\.tolerances\.'foo\.\*': matches no metric \(allowed: a glob over ",
        ),
        (
            "baseline: {tolerances: {'tracking.*': {rtool: 1}}}",
            r"^s\.yaml: baseline\.tolerances\.'tracking\.\*'\.rtool: unknown key \(allowed: rtol, "
            r"atol\)",
        ),
        (
            "set: {expect.totals.max_residual: {max: 1}}",
            r"^s\.yaml: set: key expect\.totals\.max_residual is not varied or set per sweep",
        ),
    ],
)
def test_bad_expect_and_baseline_blocks_are_one_line_errors(
    tmp_path: Path, extra: str, message: str
) -> None:
    with pytest.raises(SweepError, match=message) as info:
        _sweep(tmp_path, extra)
    assert "\n" not in str(info.value)


def test_a_scenario_file_carries_expectations(tmp_path: Path) -> None:
    base = load_scenario(FIG5)
    assert "expect" not in scenario_to_yaml(base)  # unchanged canonical YAML, unchanged hashes
    data = {**base.spec_dict(), "expect": {"rotors.*.steps_at_max": {"max": 0}}}
    s = parse_scenario(data, "x.yaml", FIG5.parent)
    assert s.expect == {"rotors.*.steps_at_max": Bound(max=0.0)}
    assert "rotors.*.steps_at_max:" in scenario_to_yaml(s)
    with pytest.raises(
        ScenarioError, match=r"^x\.yaml: expect\.'rotors\.\*\.steps_at_max'\.max: must be a number"
    ):
        parse_scenario(
            {**data, "expect": {"rotors.*.steps_at_max": {"max": "x"}}}, "x.yaml", FIG5.parent
        )


# --- tolerances and baselines --------------------------------------------------------------


def test_per_metric_tolerances_win_over_the_defaults_and_the_command_line() -> None:
    spec = BaselineSpec(
        rtol=1e-3,
        tolerances={
            "tracking.*": ToleranceSpec(rtol=0.1),
            "rotors.*.max_thrust": ToleranceSpec(atol=0.5),
        },
    )
    tol = Tolerances.of(spec, atol=1e-9)
    assert tol.for_metric("tracking.ee_pos_error_max") == (0.1, 1e-9)
    assert tol.for_metric("rotors.thrust1.max_thrust") == (1e-3, 0.5)
    assert tol.for_metric("totals.max_thrust") == (1e-3, 1e-9)
    assert Tolerances.of(spec, rtol=0.0).for_metric("totals.max_thrust") == (0.0, 0.0)


def _baseline(rows: dict[str, dict[str, object]]) -> BaselineTable:
    return BaselineTable(path=Path("b.parquet"), rows=rows, columns=("point.id",))


def test_a_comparison_is_exact_by_default_and_names_both_values() -> None:
    old = {"tracking.ee_pos_error_max": 0.001, "totals.steps": 501, "point.wall_time": 1.0}
    base = _baseline({"p": old})
    same = compare_point("p", {**old, "point.wall_time": 9.0}, base, Tolerances())
    assert same.ok and same.compared == 2  # the timing column is not compared
    nudged = 0.001 + 2e-19
    assert nudged != 0.001
    moved = compare_point("p", {**old, "tracking.ee_pos_error_max": nudged}, base, Tolerances())
    assert not moved.ok
    (change,) = moved.changes
    assert change.baseline == 0.001 and change.current == nudged
    assert change.relative_difference == pytest.approx((nudged - 0.001) / 0.001)
    assert compare_point(
        "p", {**old, "tracking.ee_pos_error_max": nudged}, base, Tolerances(rtol=1e-12)
    ).ok


def test_tolerance_is_atol_plus_rtol_times_the_baseline() -> None:
    base = _baseline({"p": {"totals.max_thrust": 10.0}})
    tol = Tolerances(rtol=0.01, atol=0.05)
    assert compare_point("p", {"totals.max_thrust": 10.149}, base, tol).ok  # 0.15 = 0.05 + 0.1
    assert not compare_point("p", {"totals.max_thrust": 10.151}, base, tol).ok


def test_undefined_values_and_missing_points() -> None:
    base = _baseline({"p": {"totals.first_flagged_t": None, "totals.max_residual": 1e-16}})
    assert compare_point(
        "p", {"totals.first_flagged_t": None, "totals.max_residual": 1e-16}, base, Tolerances()
    ).ok
    appeared = compare_point(
        "p",
        {"totals.first_flagged_t": 0.2, "totals.max_residual": 1e-16},
        base,
        Tolerances(rtol=1.0, atol=1.0),
    )
    assert [c.metric for c in appeared.changes] == ["totals.first_flagged_t"]
    assert appeared.changes[0].relative_difference is None
    new = compare_point("q", {"totals.max_residual": 1.0}, base, Tolerances())
    assert not new.ok and not new.in_baseline
    assert new.message().startswith("not in the baseline")
    assert MetricChange("m", 0.0, 1.0, 0.0, 0.0).relative_difference is None
    assert math.isclose(MetricChange("m", -2.0, -1.0, 0.0, 0.0).relative_difference or 0, 0.5)


def test_a_baseline_that_is_no_sweep_table_is_an_input_error(tmp_path: Path) -> None:
    with pytest.raises(BaselineError, match=r"table\.parquet: baseline not found \(allowed: "):
        read_baseline(tmp_path)
    (tmp_path / "x.parquet").write_text("not parquet")
    with pytest.raises(BaselineError, match=r"x\.parquet: cannot read the baseline table"):
        read_baseline(tmp_path / "x.parquet")
    pq.write_table(pa.table({"a": [1]}), tmp_path / "y.parquet")
    with pytest.raises(BaselineError, match=r"y\.parquet: not a sweep table \(no point\.id"):
        read_baseline(tmp_path / "y.parquet")
    assert BaselineError("x").exit_code == 2


def test_the_shipped_baseline_reads_back() -> None:
    b = read_baseline(DATA / "ci_gate_baseline")
    assert len(b.rows) == 4 and b.provenance["sweep"] == "ci_gate"
    assert "blas" in b.provenance and "numpy" in b.provenance["versions"]


# --- properties ----------------------------------------------------------------------------

from hypothesis import given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)


@given(value=_finite, low=st.one_of(st.none(), _finite), high=st.one_of(st.none(), _finite))
def test_a_check_holds_exactly_when_the_value_is_within_the_bounds(
    value: float, low: float | None, high: float | None
) -> None:
    if low is None and high is None:
        high = 0.0
    if low is not None and high is not None and low > high:
        low, high = high, low
    bound = Bound(min=low, max=high)
    distance, relative = margin(bound, value)
    inside = (low is None or value >= low) and (high is None or value <= high)
    assert (distance >= 0.0) == inside
    edges = [e for e in (low, high) if e is not None]
    assert abs(distance) <= max(abs(value - e) for e in edges) + 1e-9
    if relative is not None:
        assert math.copysign(1.0, relative) == math.copysign(1.0, distance) or distance == 0.0


@given(old=_finite, new=_finite, rtol=st.floats(0, 1), atol=st.floats(0, 10))
def test_a_comparison_passes_exactly_within_its_tolerance(
    old: float, new: float, rtol: float, atol: float
) -> None:
    base = _baseline({"p": {"totals.max_thrust": old}})
    result = compare_point("p", {"totals.max_thrust": new}, base, Tolerances(rtol=rtol, atol=atol))
    assert result.ok == (abs(new - old) <= atol + rtol * abs(old))
    assert compare_point("p", {"totals.max_thrust": old}, base, Tolerances()).ok
