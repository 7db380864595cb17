"""The report as a paper's figures (issue 13): one test per defect found in the report of the
paper suite and of a robot bag, and the HTML page at 390 px and 1280 px.

Each test failed on the report before its fix (see the assertion's comment for what it was).
"""

from __future__ import annotations

import dataclasses
import json
import math
from datetime import datetime
from pathlib import Path
from typing import Any

import matplotlib.colors as mcolors
import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.legend import Legend
from matplotlib.text import Annotation

from dynarm_cli.log import LogData
from dynarm_cli.report import ReportResult, build_report, plan_report
from dynarm_cli.report.figures import (
    DrawContext,
    make_figure,
    report_style,
    sample_index,
    view_plane,
)
from dynarm_cli.report.figures.style import PALETTE, ROTOR_PALETTE
from dynarm_cli.report.kinematics import robot_snapshots
from dynarm_cli.report.select import PlannedFigure, describe_logs
from dynarm_cli.report.tables import metrics_rows, provenance
from tests.report_support import _chromium, _figure_blocks, _paper


def _draw(logs: list[LogData], key: str) -> Figure:
    """Draw figure ``key`` of the report of ``logs`` (without caption)."""
    planned, _ = plan_report(logs)
    match = next(p for p in planned if p.spec.key == key)
    with report_style():
        return make_figure(match, DrawContext()).figure


def _renderer(fig: Figure) -> Any:
    """An Agg renderer of ``fig`` (drawn once)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return canvas.get_renderer()


def _axes(fig: Figure, title_start: str) -> list:  # type: ignore[type-arg]
    return [a for a in fig.axes if a.get_title(loc="left").startswith(title_start)]


def _planned(logs: list[LogData], key: str) -> PlannedFigure:
    planned, _ = plan_report(logs)
    return next(p for p in planned if p.spec.key == key)


# --------------------------------------------------------------------------------------------
# 1. metrics / provenance / Tables II and III


def test_provenance_shows_whole_file_names_and_short_hashes(logs: dict[str, LogData]) -> None:
    folder = "/home/user/experiments/reports/paper/"
    names = ["09_fig8_figure_eight_simulate_separated/sim.mcap", "00_fig5_case_A_plan/plan.mcap"]
    runs = [
        dataclasses.replace(logs["s8"], path=folder + names[0]),
        dataclasses.replace(logs["A"], path=folder + names[1]),
    ]
    from dynarm_cli.report.pdf_pages import cover_page

    prov = provenance(describe_logs(runs), datetime(2026, 1, 1))
    assert prov.folder == folder
    assert [r[1] for r in prov.rows] == names
    assert all(len(r[3]) <= 13 for r in prov.rows)  # was the 64-digit hash
    assert prov.hashes[0] == logs["s8"].meta.scenario_hash
    fig = cover_page("t", metrics_rows(describe_logs(runs)), prov, [])
    cells = [t.get_text() for ax in fig.axes for t in ax.texts] + [
        c.get_text().get_text()
        for ax in fig.axes
        for tab in ax.tables
        for c in tab.get_celld().values()
    ]
    # was "…_separated/sim.mca": the name cut at 64 characters
    assert names[0] in cells and names[1] in cells


def test_unsolved_id_shows_a_dash(logs: dict[str, LogData]) -> None:
    rows = metrics_rows(describe_logs([logs["sC"], logs["sC_sep"], logs["sC_qs"]]))
    solve = [r[13] for r in rows]
    assert solve[0] != "–" and solve[1] == "–" and solve[2] == "–"  # was "0.0 / 0.0"


def test_tables_ii_and_iii_come_from_the_logs(logs: dict[str, LogData]) -> None:
    from dynarm_cli.report.paper_tables import table_ii, table_iii

    infos = describe_logs([logs[c] for c in "ABCD"])
    [t2] = table_ii(infos)
    assert t2.title == "Table II: robot parameters (dynarm3)"
    rows = {r[0]: r for r in t2.rows}
    assert rows["joint1_yaw, joint1_pitch"][2:5] == ("20", "60", "18.8")  # root joint
    assert rows["joint2_yaw … joint3_pitch (4)"][2:5] == ("20", "56", "6.9")
    assert rows["thrust1 … thrust3 (3)"][5] == "0 … 38"
    assert "total mass" in t2.note
    t3 = table_iii(infos)
    assert t3 is not None
    assert [r[:3] for r in t3.rows] == [
        ("A", "1.0 E_Nq", "10.0 E_Nr"),
        ("B", "1.0 E_Nq", "1.0 E_Nr"),
        ("C", "1.0 E_Nq", "0.1 E_Nr"),
        ("D", "1.0 E_Nq", "0.01 E_Nr"),
    ]


def test_report_has_tables_ii_and_iii(full_report: tuple[ReportResult, Path, float]) -> None:
    _, out, _ = full_report
    text = (out / "report.html").read_text(encoding="utf-8")
    assert '<section id="table2">' in text and '<section id="table3">' in text


# --------------------------------------------------------------------------------------------
# figure numbers


def test_figures_are_numbered_as_in_the_paper(
    logs: dict[str, LogData], full_report: tuple[ReportResult, Path, float]
) -> None:
    planned, _ = plan_report(_paper(logs))
    numbers = {p.spec.key: p.spec.number for p in planned}
    assert numbers == {
        "fig5": "Fig. 5",
        "fig6": "Fig. 6",
        "fig7": "Fig. 7",
        "baselines": "Fig. S1",  # was "Baselines" (lowercase caption in the PDF)
        "fig5-2": "Fig. S2",  # was "Fig. 5-2", no such figure in the paper
        "fig8": "Fig. 8",
        "fig9": "Fig. 9",
    }
    _, out, _ = full_report
    text = (out / "report.html").read_text(encoding="utf-8")
    assert "Fig. 5-2" not in text and "<strong>Fig. S1: Controller comparison" in text


# --------------------------------------------------------------------------------------------
# 2. Fig. 5


def test_fig5_legend_target_caption_and_colour_bar(logs: dict[str, LogData]) -> None:
    fig = _draw([logs["C"]], "fig5")
    [ax1] = _axes(fig, "(1)")
    [ax2] = _axes(fig, "(2)")
    renderer = _renderer(fig)
    legend = ax2.get_legend()
    assert isinstance(legend, Legend)
    # the legend sits in its panel (it floated below panel (2))
    assert ax2.bbox.contains(*legend.get_window_extent(renderer).corners().mean(axis=0))
    # the target is a wide pale band under the planned line (it was hidden under it)
    widths = sorted(line.get_linewidth() for line in ax2.get_lines())
    assert widths[-1] >= 3.0 and widths[0] <= 1.2
    # the colour bar touches panel (1) (it sat far from it)
    bars = [a for a in [*fig.axes, *ax1.child_axes] if a.get_ylabel() == "snapshot time [s]"]
    assert bars and bars[0].get_position().x0 - ax1.get_position().x1 < 0.03
    caption = _planned([logs["C"]], "fig5").spec.caption
    assert "(3)–" not in caption and "(3) onwards" in caption  # was a dangling "(3)–"


def test_fig5_of_the_figure_eight_looks_across_the_arm(logs: dict[str, LogData]) -> None:
    snaps = robot_snapshots(logs["f8"])
    body = np.concatenate([s.joints for s in snaps])
    # x–y, from above: the y–z view looked down the arm (along x) and tangled the snapshots
    assert view_plane(logs["f8"].ee_pos, body) == (0, 1)
    fig = _draw([logs["f8"]], "fig5")
    [ax1] = _axes(fig, "(1)")
    assert (ax1.get_xlabel(), ax1.get_ylabel()) == ("x [m]", "y [m]")


# --------------------------------------------------------------------------------------------
# 3. Fig. 6


def test_fig6_torque_panels_have_their_own_scale(logs: dict[str, LogData]) -> None:
    fig = _draw([logs[c] for c in "ABCD"], "fig6")
    tau_axes = [a for a in fig.axes if a.get_ylabel() == "τ [N·m]"]
    spans = [np.ptp(a.get_ylim()) for a in tau_axes]
    # was ±60 N·m in every row: cases C and D were flat lines at zero
    assert spans[3] < 10.0 and spans[0] > 50.0
    labels = [a.get_ylabel() for a in fig.axes if a.get_ylabel().endswith("λ [N]")]
    assert labels[3] == "case D, W2 = 0.01\nλ [N]"  # the row labels did not give W2
    # the limits off a panel's scale are named above it
    assert "off scale: peak ±56–60 N·m" in tau_axes[3].get_title(loc="right")


def test_fig6_limit_label_is_above_its_line(logs: dict[str, LogData]) -> None:
    fig = _draw([logs["A"], logs["D"]], "fig6")
    ax = next(a for a in fig.axes if a.get_ylabel() == "τ [N·m]")
    renderer = _renderer(fig)
    levels = [line.get_ydata()[0] for line in ax.get_lines() if line.get_linestyle() == "--"]
    pixels = [ax.transData.transform((0.0, y))[1] for y in levels]
    for note in (c for c in ax.get_children() if isinstance(c, Annotation)):
        box = note.get_window_extent(renderer)
        # the dashed 56 N·m line ran through the "peak" label
        assert not any(box.y0 + 0.5 < p < box.y1 - 0.5 for p in pixels), note.get_text()


# --------------------------------------------------------------------------------------------
# 4. Fig. 7


def test_fig7_shows_the_error_and_the_joints(logs: dict[str, LogData]) -> None:
    fig = _draw([logs["sC"]], "fig7")
    [err] = _axes(fig, "(b) end-effector error")
    labels = [line.get_label() for line in err.get_lines()]
    assert {"x", "y", "z", "‖p − p_target‖"} <= set(labels)
    [joints] = _axes(fig, "(c) joint angle error")  # there was no joint panel
    assert joints.get_ylabel() == "q − q_des [mrad]"
    log = logs["sC"]
    assert log.q_true is not None
    j = log.meta.joint_names.index("joint1_pitch")
    drawn = next(line for line in joints.get_lines() if "joint1_pitch" in str(line.get_label()))
    expected = 1e3 * (log.q_true - log.q_des)[sample_index(log.n_steps), j]
    assert np.allclose(np.asarray(drawn.get_ydata()), expected)
    assert _axes(fig, "(d) joint velocity error")


# --------------------------------------------------------------------------------------------
# 5. baselines


def test_baselines_curves_stay_visible_and_b_has_a_legend(logs: dict[str, LogData]) -> None:
    fig = _draw([logs["sC"], logs["sC_sep"], logs["sC_qs"]], "baselines")
    [ax_e] = _axes(fig, "(a)")
    styles = {line.get_label().split(" ")[0]: line.get_linestyle() for line in ax_e.get_lines()}
    # integrated and quasi_static lay on top of each other in one style
    assert len({styles["integrated"], styles["separated"], styles["quasi_static"]}) == 3
    qs = next(t for t in ax_e.get_legend().get_texts() if t.get_text().startswith("quasi_static"))
    assert "≈ integrated" in qs.get_text()
    [ax_b] = _axes(fig, "(b)")
    assert isinstance(ax_b.get_legend(), Legend)  # panel (b) had no legend


# --------------------------------------------------------------------------------------------
# 7. Fig. 8


def test_fig8_3d_panel_is_to_scale_and_large(logs: dict[str, LogData]) -> None:
    fig = _draw([logs["f8"]], "fig8")
    ax3 = next(a for a in fig.axes if a.name == "3d")
    spans = [np.ptp(ax3.get_xlim()), np.ptp(ax3.get_ylim()), np.ptp(ax3.get_zlim())]
    assert spans == pytest.approx([spans[0]] * 3)  # axes were not to scale
    assert np.allclose(ax3.get_box_aspect(), ax3.get_box_aspect()[0])
    # the projected data box covers 31 % of the figure (18 % before: the panel was small)
    from mpl_toolkits.mplot3d import proj3d

    _renderer(fig)
    corners = np.meshgrid(ax3.get_xlim(), ax3.get_ylim(), ax3.get_zlim())
    px, py, _ = proj3d.proj_transform(*(c.ravel() for c in corners), ax3.get_proj())
    pts = ax3.transData.transform(np.c_[px, py])
    area = float(np.ptp(pts[:, 0]) * np.ptp(pts[:, 1])) / (fig.bbox.width * fig.bbox.height)
    assert area > 0.25


# --------------------------------------------------------------------------------------------
# 8. Fig. 9


def test_fig9_draws_the_speed_limits(logs: dict[str, LogData]) -> None:
    fig = _draw([logs["s8"]], "fig9")
    [ax_v] = _axes(fig, "(c) joint velocity")
    dashed = sorted(
        round(float(line.get_ydata()[0]), 3)
        for line in ax_v.get_lines()
        if line.get_linestyle() == "--"
    )
    assert dashed == [-6.9, 6.9]  # the caption promised them; none was drawn
    assert ax_v.get_title(loc="right") == "off scale: max ±18.8 rad/s"


def test_fig9_says_where_the_torque_jumps(logs: dict[str, LogData]) -> None:
    fig = _draw([logs["s8"]], "fig9")
    [ax_tau] = _axes(fig, "(b) applied joint torque")
    notes = [c.get_text() for c in ax_tau.get_children() if isinstance(c, Annotation)]
    [jump] = [n for n in notes if "Δτ" in n]
    assert jump.startswith("joint1_yaw: Δτ = 79 N·m in one 1 ms step\nat t = 1.255 s")
    assert "the two circles meet" in jump


def test_joint_and_rotor_colours_differ() -> None:
    def rgb(c: str) -> np.ndarray:
        return np.array(mcolors.to_rgb(c))

    # joint3_pitch (#56B4E9) and thrust2 (#88CCEE) were nearly the same colour (0.22 apart in
    # RGB); dynarm3's six skeleton joints against its three rotors
    gaps = [np.linalg.norm(rgb(j) - rgb(r)) for j in PALETTE[:6] for r in ROTOR_PALETTE[:3]]
    assert min(gaps) > 0.3


# --------------------------------------------------------------------------------------------
# 9. robot runs


def test_closed_path_tells_a_figure_eight_from_a_swing(logs: dict[str, LogData]) -> None:
    from dynarm_cli.report.figures.robot_run import is_closed_path

    assert is_closed_path(logs["s8"].ee_pos_target)
    assert not is_closed_path(logs["sC"].ee_pos_target)  # a point-to-point swing
    assert not is_closed_path(np.full((10, 3), np.nan))


def test_topic_gaps_are_found() -> None:
    from dynarm_cli.report.recorded import TopicTiming

    t = np.arange(0.0, 1.0, 0.002)
    t = np.delete(t, np.s_[100:110])  # 10 messages dropped: one 22 ms gap at 0.198 s
    timing = TopicTiming("/x", "std_msgs/msg/Float32", t)
    starts, lengths = timing.gaps()
    assert timing.rate_hz == pytest.approx(500.0)
    assert starts == pytest.approx([0.198]) and lengths == pytest.approx([0.022])


def test_robot_run_report_labels_and_figures(tmp_path: Path) -> None:
    from dynarm_cli.model.robot import RobotModel
    from dynarm_cli.runs.load import load_dataset
    from tests.report_support import ROOT

    bag = ROOT / "dynarm_cli" / "data" / "samples" / "robot_run.bag"
    robot = RobotModel.from_file(ROOT / "robots" / "dynarm3" / "robot.yaml")
    result = build_report([load_dataset([bag])], tmp_path, ("html",), robot=robot)
    # was fig7 "in simulation" and fig9 through the figure-eight template
    assert result.figures == (
        "robot-tracking",
        "robot-actuators",
        "robot-id-check",
        "robot-solve-time",
        "robot-topics",
    )
    assert result.skipped == ()
    text = (tmp_path / "report.html").read_text(encoding="utf-8")
    blocks = _figure_blocks(text)
    assert (
        "Fig. R1: End-effector and joint tracking: #1 robot_run (robot run, ROS 1 bag"
        in (blocks["robot-tracking"])
    )
    assert "simulat" not in blocks["robot-tracking"].split("<figcaption>")[1]
    assert "<td>robot</td>" in text and "W2 = ?" not in text
    assert "consistent: max |Δτ|" in blocks["robot-id-check"]


def test_robot_run_shows_a_joint_offset(tmp_path: Path) -> None:
    """A bag whose measured joint2_pitch is 0.02 rad off its command (a calibration offset):
    Fig. R1(c) shows it as a flat 20 mrad line (there was no joint-tracking figure)."""
    from dynarm_cli.model.robot import RobotModel
    from dynarm_cli.report.render import _context, report_logs
    from dynarm_cli.runs.load import load_dataset
    from tests.report_support import ROOT

    bag = load_dataset([ROOT / "dynarm_cli" / "data" / "samples" / "robot_run.bag"])
    q_meas = bag.quantities["q_meas"]
    j = q_meas.labels.index("joint2_pitch")
    q_meas.values[:, j] += 0.02
    robot = RobotModel.from_file(ROOT / "robots" / "dynarm3" / "robot.yaml")
    logs = report_logs([bag], robot)
    planned, _ = plan_report(logs)
    tracking = next(p for p in planned if p.kind == "robot-tracking")
    with report_style():
        fig = make_figure(tracking, _context([bag], logs, robot, [])).figure
    [ax_q] = _axes(fig, "(c) joint angle error")
    line = next(ln for ln in ax_q.get_lines() if str(ln.get_label()).startswith("joint2_pitch"))
    y = np.asarray(line.get_ydata())
    assert np.median(y) == pytest.approx(20.0, abs=1.0) and np.ptp(y) < 2.0
    assert "max |e| 20" in str(line.get_label())


def test_robot_run_without_a_robot_skips_the_id_check(tmp_path: Path) -> None:
    from dynarm_cli.runs.load import load_dataset
    from tests.report_support import ROOT

    bag = ROOT / "dynarm_cli" / "data" / "samples" / "robot_run.bag"
    result = build_report([load_dataset([bag])], tmp_path, ("html",))
    assert "robot-id-check" not in result.figures
    [skip] = [s for s in result.skipped if s.figure == "robot-id-check"]
    assert "no robot model given (--robot)" in skip.reason


# --------------------------------------------------------------------------------------------
# the HTML page at phone and desktop width

_MEASURE = """<script>
window.addEventListener('load', () => {
  parent.postMessage(JSON.stringify({inner: window.innerWidth,
    page: document.documentElement.scrollWidth,
    tables: [...document.querySelectorAll('.table-scroll')].map(e => [e.scrollWidth, e.clientWidth])}), '*');
});
</script>"""


@pytest.mark.parametrize("width", [390, 1280])
def test_html_page_does_not_overflow(
    full_report: tuple[ReportResult, Path, float], tmp_path: Path, width: int
) -> None:
    """The page body never scrolls sideways; at 1280 px no table needs its own scroll bar.

    Headless Chromium does not make windows narrower than 500 px, so the page is measured in an
    iframe of the width, from a copy with a measuring script (the report itself has none).
    """
    _, out, _ = full_report
    page = (out / "report.html").read_text(encoding="utf-8")
    (tmp_path / "page.html").write_text(page.replace("</body>", _MEASURE + "</body>"))
    (tmp_path / "frame.html").write_text(
        f'<!DOCTYPE html><html><body style="margin:0"><iframe src="page.html" '
        f'style="width:{width}px;height:1200px;border:0"></iframe><pre id="out"></pre><script>'
        "addEventListener('message', e => { document.getElementById('out').textContent = e.data; });"
        "</script></body></html>"
    )
    proc = _chromium(
        ["--window-size=1400,1300", "--virtual-time-budget=8000", "--dump-dom",
         (tmp_path / "frame.html").as_uri()],
        tmp_path,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    found = proc.stdout.split('<pre id="out">', 1)[1].split("</pre>", 1)[0]
    m = json.loads(found)
    assert m["inner"] == width
    assert m["page"] <= width, m
    if width >= 1280:
        # the metrics and provenance tables were wider than a 1280 px window
        assert all(scroll <= client for scroll, client in m["tables"]), m
    assert not math.isnan(float(m["page"]))


def test_fig6_keeps_its_column_titles(logs: dict[str, LogData]) -> None:
    fig = _draw([logs[c] for c in "ABCD"], "fig6")
    titles = [a.get_title() for a in fig.axes if a.get_title()]
    # pinning the panel titles at fixed margins once blanked these centre titles
    assert titles == ["thrust λ", "joint torque τ", "moment by thrust Bλ"]


@pytest.mark.parametrize(
    ("key", "names"),
    [
        ("fig5", ["C"]),
        ("fig6", ["A", "B", "C", "D"]),
        ("fig7", ["sC"]),
        ("fig9", ["s8"]),
        ("baselines", ["sC", "sC_sep", "sC_qs"]),
    ],
)
def test_fixed_margin_figures_keep_their_labels_on_the_canvas(
    logs: dict[str, LogData], key: str, names: list[str]
) -> None:
    fig = _draw([logs[n] for n in names], key)
    renderer = _renderer(fig)
    canvas = fig.bbox
    for ax in fig.axes:
        box = ax.get_tightbbox(renderer)
        assert box is not None
        assert box.x0 >= canvas.x0 - 1 and box.x1 <= canvas.x1 + 1, ax.get_title(loc="left")
        assert box.y0 >= canvas.y0 - 1 and box.y1 <= canvas.y1 + 1, ax.get_title(loc="left")
    for legend in fig.legends:
        box = legend.get_window_extent(renderer)
        assert box.y0 >= canvas.y0 - 1
