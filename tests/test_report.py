"""Report generator: figure selection, skipped figures, PDF and HTML output (rendered).

The logs and fixtures are in :mod:`tests.report_support` (see there).
"""

from __future__ import annotations

import dataclasses
import html
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dynarm_cli.errors import DynarmError
from dynarm_cli.log import LogData
from dynarm_cli.report import ReportError, ReportResult, Skipped, build_report, plan_report
from dynarm_cli.report import render_png as report_render_png
from dynarm_cli.report.figures import sample_index, view_plane
from dynarm_cli.report.kinematics import robot_snapshots
from dynarm_cli.report.tables import METRIC_COLUMNS, metrics_rows
from tests.report_support import (
    PDFTOPPM,
    ROOT,
    _chromium,
    _figure_blocks,
    _html,
    _keys,
    _png_colours,
    _require,
    _runs,
)

# --------------------------------------------------------------------------------------------
# package


def test_import_does_not_load_matplotlib_or_pinocchio() -> None:
    code = (
        "import sys, dynarm_cli.report; "
        "bad = [m for m in ('matplotlib', 'pinocchio') if m in sys.modules]; "
        "print(','.join(bad)); sys.exit(1 if bad else 0)"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 0, f"imported at package import: {proc.stdout.strip()}"


def test_report_error_is_a_dynarm_error() -> None:
    assert issubclass(ReportError, DynarmError)


def test_unknown_format_names_the_allowed_ones(logs: dict[str, LogData], tmp_path: Path) -> None:
    with pytest.raises(ReportError, match=r"'docx'.*allowed: pdf, html"):
        build_report(_runs([logs["A"]]), tmp_path, formats=("docx",))
    assert list(tmp_path.iterdir()) == []


def test_no_logs_is_an_error(tmp_path: Path) -> None:
    with pytest.raises(ReportError, match="no logs"):
        build_report(_runs([]), tmp_path)


def test_sim_log_without_a_task_gets_the_generic_tracking_figures(
    logs: dict[str, LogData], tmp_path: Path
) -> None:
    """A robot log analysed from a bag has no scenario task: Figs. 7 and 9 are still drawn."""
    log = logs["sC"]
    no_task = dataclasses.replace(
        log, meta=dataclasses.replace(log.meta, scenario_yaml="name: x\n")
    )
    result = build_report(_runs([no_task]), tmp_path, ("html",))
    assert set(result.figures) == {"fig7", "fig9"}


def test_sample_index_caps_points_and_keeps_the_ends() -> None:
    idx = sample_index(2512)
    assert len(idx) <= 1001 and idx[0] == 0 and idx[-1] == 2511
    assert np.all(np.diff(idx) > 0)
    assert np.array_equal(sample_index(800), np.arange(800))


def test_view_plane(logs: dict[str, LogData]) -> None:
    snaps = robot_snapshots(logs["A"])
    body = np.concatenate([s.joints for s in snaps])
    assert view_plane(logs["A"].ee_pos, body) == (0, 2)  # paper swing-up: side view x–z
    assert view_plane(logs["f8"].ee_pos_target) == (1, 2)  # figure-eight in y–z
    assert view_plane(np.zeros((5, 3))) == (0, 2)


# --------------------------------------------------------------------------------------------
# figure selection


def test_one_plan_log_gives_fig5_only(
    logs: dict[str, LogData], tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    result, text = _html(tmp_path, [logs["A"]])
    assert capfd.readouterr() == ("", "")  # no printing, no warnings
    assert _keys(result) == ("fig5",)
    assert result.skipped == ()
    assert result.files == (tmp_path / "report.html",)
    assert list(_figure_blocks(text)) == ["fig5"]


def test_four_cases_give_fig5_and_fig6_in_table_iii_order(logs: dict[str, LogData]) -> None:
    shuffled = [logs["W05"], logs["C"], logs["A"], logs["D"], logs["B"]]
    planned, skipped = plan_report(shuffled)
    assert [p.spec.key for p in planned] == ["fig5", "fig6"]
    assert skipped == []
    rows = next(p for p in planned if p.kind == "fig6").logs
    assert [r.short_variant for r in rows] == ["case A", "case B", "case C", "case D", "W2 = 0.5"]
    # Fig. 5 shows the case C plan (all cases plan the same motion).
    assert planned[0].logs[0].case == "C"


def test_same_weights_twice_gives_no_fig6(logs: dict[str, LogData]) -> None:
    planned, _ = plan_report([logs["C"], logs["C"]])
    assert [p.spec.key for p in planned] == ["fig5"]


def test_duplicate_weight_row_is_reported(logs: dict[str, LogData]) -> None:
    planned, skipped = plan_report([logs["A"], logs["B"], logs["B"]])
    assert [p.spec.key for p in planned] == ["fig5", "fig6"]
    assert [s.figure for s in skipped] == ["fig6 row"]
    assert "same weights" in skipped[0].reason


def test_min_jerk_sim_gives_fig7(logs: dict[str, LogData], tmp_path: Path) -> None:
    result, _ = _html(tmp_path, [logs["sC"]])
    assert _keys(result) == ("fig7",)
    assert result.skipped == ()


def test_figure_eight_sim_gives_fig8_and_fig9(logs: dict[str, LogData], tmp_path: Path) -> None:
    result, text = _html(tmp_path, [logs["s8"]])
    assert _keys(result) == ("fig8", "fig9")
    assert set(_figure_blocks(text)) == {"fig8", "fig9"}


def test_figure_eight_plan_gives_fig5_and_fig8(logs: dict[str, LogData]) -> None:
    planned, _ = plan_report([logs["f8"]])
    assert [p.spec.key for p in planned] == ["fig5", "fig8"]


def test_three_controllers_give_baselines_integrated_first(
    logs: dict[str, LogData], tmp_path: Path
) -> None:
    result, text = _html(tmp_path, [logs["sC_qs"], logs["sC_sep"], logs["sC"]])
    assert _keys(result) == ("fig7", "baselines")
    planned, _ = plan_report([logs["sC_qs"], logs["sC_sep"], logs["sC"]])
    base = next(p for p in planned if p.kind == "baselines")
    assert [i.controller for i in base.logs] == ["integrated", "separated", "quasi_static"]
    # Fig. 7 shows the integrated controller.
    assert next(p for p in planned if p.kind == "fig7").logs[0].controller == "integrated"
    assert "separated" in _figure_blocks(text)["baselines"]


def test_one_controller_gives_no_baselines(logs: dict[str, LogData]) -> None:
    planned, _ = plan_report([logs["sC"], logs["sC"]])
    assert [p.spec.key for p in planned] == ["fig7"]


def test_groups_get_unique_keys(logs: dict[str, LogData]) -> None:
    planned, _ = plan_report([logs["A"], logs["f8"], logs["x2"]])
    assert [p.spec.key for p in planned] == ["fig5", "fig5-2", "fig8", "fig5-3"]


# --------------------------------------------------------------------------------------------
# missing data, other robots, diverged runs


def test_missing_applied_channel_skips_fig9_only(logs: dict[str, LogData], tmp_path: Path) -> None:
    no_tau = dataclasses.replace(logs["s8"], tau_applied=None)
    result, text = _html(tmp_path, [no_tau])
    assert _keys(result) == ("fig8",)
    assert result.skipped == (
        Skipped("fig9", "log <log #1 in memory>: no applied joint torque channel"),
    )
    assert "no applied joint torque channel" in text


def test_missing_applied_channel_leaves_log_out_of_baselines(logs: dict[str, LogData]) -> None:
    no_thrust = dataclasses.replace(logs["sC_qs"], thrust_applied=None)
    planned, skipped = plan_report([logs["sC"], logs["sC_sep"], no_thrust])
    base = next(p for p in planned if p.kind == "baselines")
    assert [i.controller for i in base.logs] == ["integrated", "separated"]
    assert [s.figure for s in skipped] == ["baselines"]
    assert "no applied thrust channel" in skipped[0].reason


def test_other_robot_draws_every_panel(logs: dict[str, LogData], tmp_path: Path) -> None:
    x2 = [logs["x2"], logs["x2_A"], logs["x2_sim"]]
    result, text = _html(tmp_path, x2)
    assert _keys(result) == ("fig5", "fig6", "fig7")
    assert result.skipped == ()
    snaps = robot_snapshots(logs["x2"])
    assert snaps[0].rotor_pos.shape == (8, 3) and len(snaps) == 8
    fig6 = _figure_blocks(text)["fig6"]
    assert "thrust8" in fig6 and "joint4_pitch" in fig6


def test_missing_robot_skips_snapshots_only(logs: dict[str, LogData], tmp_path: Path) -> None:
    log = logs["A"]
    settings = {**log.meta.settings, "robot_file": "/nonexistent/foo/robot.yaml"}
    meta = dataclasses.replace(log.meta, robot_name="foo", settings=settings)
    result, text = _html(tmp_path, [dataclasses.replace(log, meta=meta)])
    assert _keys(result) == ("fig5",)
    assert len(result.skipped) == 1
    skip = result.skipped[0]
    assert skip.figure == "fig5 snapshots"
    assert skip.reason.startswith(f"log {log.path}: ")
    assert "'/nonexistent/foo/robot.yaml' does not exist" in skip.reason
    assert "robot 'foo' is not a builtin robot" in skip.reason
    assert "robot snapshots skipped" in _figure_blocks(text)["fig5"]


def test_robot_with_other_joints_skips_snapshots(logs: dict[str, LogData], tmp_path: Path) -> None:
    log = logs["x2"]
    robot_file = str(ROOT / "robots" / "dynarm3" / "robot.yaml")
    settings = {**log.meta.settings, "robot_file": robot_file}
    meta = dataclasses.replace(log.meta, robot_name="dynarm3", settings=settings)
    result, _ = _html(tmp_path, [dataclasses.replace(log, meta=meta)])
    assert _keys(result) == ("fig5",)
    assert [s.figure for s in result.skipped] == ["fig5 snapshots"]
    assert re.search(
        r"joints of robot \S+ \(12\) differ from the log's \(16\)", result.skipped[0].reason
    )


def test_diverged_log_is_drawn_and_marked_incomplete(diverged: LogData, tmp_path: Path) -> None:
    result, text = _html(tmp_path, [diverged])
    assert _keys(result) == ("fig7",)
    fig7 = _figure_blocks(text)["fig7"]
    assert "incomplete: SimulationDivergedError: t=0.4000 s" in fig7  # figcaption
    assert "<svg" in fig7
    assert "incomplete: SimulationDivergedError" in text.split('<section id="figures"')[0]


def test_infeasible_sim_of_other_robot_is_marked_incomplete(logs: dict[str, LogData]) -> None:
    log = logs["x2_sim"]
    assert not log.complete and "InfeasibleIDError" in log.error
    planned, _ = plan_report([log])
    assert "incomplete: InfeasibleIDError" in planned[0].spec.title


# --------------------------------------------------------------------------------------------
# metrics and provenance


def test_metrics_rows_follow_the_summary(logs: dict[str, LogData]) -> None:
    from dynarm_cli.metrics.summary import summarize
    from dynarm_cli.report.select import describe_logs

    infos = describe_logs([logs["A"], logs["sC"]])
    rows = metrics_rows(infos)
    header = [h for h, _ in METRIC_COLUMNS]
    plan, sim = (dict(zip(header, r, strict=True)) for r in rows)
    assert plan["kind"] == "plan" and plan["ee err max [mm]"] == "–"
    tracking = summarize(logs["sC"]).tracking
    assert tracking is not None and tracking.ee_pos_error_max is not None
    assert sim["ee err max [mm]"] == f"{1e3 * tracking.ee_pos_error_max:.2f}"
    assert sim["controller / case"] == "integrated, case C"
    assert float(plan["peak |τ| [N·m]"]) == pytest.approx(
        np.max(np.abs(logs["A"].tau[:, [1, 5, 9]])), abs=0.01
    )
    assert plan["status"] == "complete"


def test_output_is_deterministic_apart_from_the_date(
    logs: dict[str, LogData], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    pair = [logs["A"], logs["s8"]]
    first, second = tmp_path / "1", tmp_path / "2"
    build_report(_runs(pair), first)
    build_report(_runs(pair), second)
    for name in ("report.pdf", "report.html"):
        assert (first / name).read_bytes() == (second / name).read_bytes(), name
    assert "2023-11-14 22:13:20 UTC" in (first / "report.html").read_text(encoding="utf-8")


def test_html_escapes_text(logs: dict[str, LogData], tmp_path: Path) -> None:
    log = logs["A"]
    evil = '<script>alert("x")</script>&'
    meta = dataclasses.replace(log.meta, scenario_name=evil)
    _, text = _html(tmp_path, [dataclasses.replace(log, meta=meta)], title="R&D <report>")
    assert "<script>" not in text
    assert html.escape(evil) in text
    assert "<title>R&amp;D &lt;report&gt;</title>" in text


# --------------------------------------------------------------------------------------------
# the full report: PDF and HTML, rendered


FULL_FIGURES = ("fig5", "fig6", "fig7", "baselines", "fig5-2", "fig8", "fig9")


def test_full_report_figures_files_and_time(
    full_report: tuple[ReportResult, Path, float],
) -> None:
    result, out, seconds = full_report
    assert result.figures == FULL_FIGURES
    assert result.skipped == ()
    assert result.files == (out / "report.pdf", out / "report.html")
    # Only the two reports: no temporary files left behind.
    assert sorted(p.name for p in out.iterdir()) == ["report.html", "report.pdf"]
    assert seconds < 60.0, f"building the paper report took {seconds:.1f} s"


def test_pdf_metadata(full_report: tuple[ReportResult, Path, float]) -> None:
    _, out, _ = full_report
    data = (out / "report.pdf").read_bytes()
    assert data.startswith(b"%PDF-")
    assert re.search(rb"/Title \(dynarm paper report\)", data)
    assert re.search(rb"/Creator \(dynarm \d", data)


def test_pdf_pages_are_non_blank(
    full_report: tuple[ReportResult, Path, float], tmp_path: Path
) -> None:
    pdftoppm = _require(PDFTOPPM, "pdftoppm (poppler-utils)")
    result, out, _ = full_report
    proc = subprocess.run(
        [pdftoppm, "-r", "30", "-png", str(out / "report.pdf"), str(tmp_path / "page")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    pages = sorted(tmp_path.glob("page*.png"))
    assert len(pages) == 2 + len(result.figures)  # cover, Tables II and III, the figures
    for page in pages:
        assert _png_colours(page) > 1, f"{page.name} is blank"


def test_html_is_self_contained_and_responsive(
    full_report: tuple[ReportResult, Path, float],
) -> None:
    result, out, _ = full_report
    text = (out / "report.html").read_text(encoding="utf-8")
    assert text.startswith("<!DOCTYPE html>")
    assert '<meta name="viewport" content="width=device-width, initial-scale=1">' in text
    assert "<?xml" not in text and "<!DOCTYPE svg" not in text
    assert not re.search(r"<(script|link|img|iframe)\b", text)
    # Only in-page links and inline data (the colour bars' raster strips).
    assert not re.search(r"""(src|href)\s*=\s*["'](?!#|data:image/png;base64,)""", text)
    assert "@import" not in text and "url(http" not in text
    blocks = _figure_blocks(text)
    assert tuple(blocks) == result.figures
    for key, block in blocks.items():
        assert block.count("<svg") == 1 and "<figcaption>" in block, key
    assert "figure svg { display: block; width: 100%; height: auto; }" in text
    assert "overflow-x: auto" in text and '<div class="table-scroll"><table>' in text
    # SVG ids are unique across the page.
    ids = re.findall(r'\bid="([^"]+)"', text)
    assert len(ids) == len(set(ids))
    assert '<section id="provenance">' in text and "<dt>report date</dt>" in text
    for log in ("/A.mcap", "fig8_figure_eight", "0.1.0"):
        assert log in text.split('<section id="provenance">')[1]


def test_chromium_loads_the_html_without_errors(
    full_report: tuple[ReportResult, Path, float], tmp_path: Path
) -> None:
    result, out, _ = full_report
    proc = _chromium(["--dump-dom", (out / "report.html").as_uri()], tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    console = [line for line in proc.stderr.splitlines() if "CONSOLE" in line or "Uncaught" in line]
    assert console == []
    dom = proc.stdout
    figures = re.findall(r'<figure id="([^"]+)">\s*<svg\b', dom)
    assert tuple(figures) == result.figures
    assert "<table>" in dom


@pytest.mark.parametrize("width", [390, 1280])
def test_chromium_screenshots_are_non_blank(
    full_report: tuple[ReportResult, Path, float], tmp_path: Path, width: int
) -> None:
    _, out, _ = full_report
    shot = tmp_path / f"shot_{width}.png"
    proc = _chromium(
        [
            "--hide-scrollbars",
            f"--window-size={width},1600",
            f"--screenshot={shot}",
            (out / "report.html").as_uri(),
        ],
        tmp_path,
    )
    assert proc.returncode == 0 and shot.is_file(), proc.stderr[-2000:]
    from matplotlib.image import imread

    img = imread(str(shot))
    assert img.shape[1] == width
    assert _png_colours(shot) > 10


def test_render_png(logs: dict[str, LogData], tmp_path: Path) -> None:
    path = tmp_path / "fig6.png"
    result = report_render_png("fig6", _runs([logs[c] for c in "ABCD"]), path)
    assert result.files == (path,) and result.figures == ("fig6",)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert _png_colours(path) > 10
    with pytest.raises(ReportError, match=r"no figure 'fig9' \(they give: fig5, fig6\)"):
        report_render_png("fig9", _runs([logs[c] for c in "ABCD"]), tmp_path / "x.png")
    assert not (tmp_path / "x.png").exists()
