"""The report drawn while the runs finish (``dynarm run``): the same files as the serial report,
whatever the order of the runs and whatever the groups said; the PDF's page order."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from dynarm_cli.log.records import LogData
from dynarm_cli.report import build_report, pdf_pages
from dynarm_cli.report.suite_report import SuiteReport
from tests.report_support import _runs

ROOT = Path(__file__).resolve().parents[1]
#: Two figure groups: the Fig. 5 task (plans and simulations) and the figure-eight.
NAMES = ("A", "B", "sC", "sC_sep", "f8", "s8")
GROUPS = ("fig5", "fig5", "fig5", "fig5", "fig8", "fig8")
PDFTOTEXT = shutil.which("pdftotext")


def _serial(logs: dict[str, LogData], out: Path) -> None:
    build_report(_runs([logs[n] for n in NAMES]), out)


def _ahead(
    logs: dict[str, LogData], out: Path, order: tuple[int, ...], groups: tuple[str, ...]
) -> int:
    """The report added in ``order``; the number of figures drawn before ``finish``."""
    runs = _runs([logs[n] for n in NAMES])
    with SuiteReport(out, ("pdf", "html"), len(runs), groups=groups) as report:
        for k in order:
            report.add(k, runs[k])
        ahead = report.drawn
        report.finish()
    return ahead


def _same_files(a: Path, b: Path) -> None:
    for name in ("report.pdf", "report.html"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


@pytest.mark.parametrize(
    ("order", "groups", "drawn_ahead"),
    [
        ((0, 1, 2, 3, 4, 5), GROUPS, 4),  # fig5, fig6, fig7, baselines (the last: in finish)
        ((2, 0, 3, 1, 5, 4), GROUPS, 4),
        ((4, 5, 0, 1, 2, 3), GROUPS, 0),  # the leading group is complete with the last run
        ((0, 4, 1, 5, 2, 3), ("x", "y", "x", "y", "x", "y"), 4),  # wrong groups: 4 guesses
    ],
)
def test_report_drawn_ahead_is_the_serial_report(
    logs: dict[str, LogData],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    order: tuple[int, ...],
    groups: tuple[str, ...],
    drawn_ahead: int,
) -> None:
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    _serial(logs, tmp_path / "serial")
    assert _ahead(logs, tmp_path / "ahead", order, groups) == drawn_ahead
    _same_files(tmp_path / "serial", tmp_path / "ahead")


def test_a_page_tree_that_cannot_be_reordered_is_written_in_page_order(
    logs: dict[str, LogData], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    _serial(logs, tmp_path / "serial")
    monkeypatch.setattr(pdf_pages, "_page_list", lambda _pdf: None)
    _ahead(logs, tmp_path / "ahead", (0, 1, 2, 3, 4, 5), GROUPS)
    serial, ahead = (tmp_path / d / "report.pdf" for d in ("serial", "ahead"))
    assert ahead.read_bytes() != serial.read_bytes()  # another object order ...
    if PDFTOTEXT is None:
        pytest.skip("pdftotext (poppler-utils) not installed")
    text = [
        subprocess.run([PDFTOTEXT, str(p), "-"], capture_output=True, check=True, text=True).stdout
        for p in (serial, ahead)
    ]
    assert text[0] == text[1]  # ... the same pages in the same order


def test_pdf_pages_start_with_the_cover_and_the_tables(
    logs: dict[str, LogData], tmp_path: Path
) -> None:
    if PDFTOTEXT is None:
        pytest.skip("pdftotext (poppler-utils) not installed")
    _ahead(logs, tmp_path, (0, 1, 2, 3, 4, 5), GROUPS)
    pages = subprocess.run(
        [PDFTOTEXT, str(tmp_path / "report.pdf"), "-"], capture_output=True, check=True, text=True
    ).stdout.split("\f")
    assert "Metrics" in pages[0] and "Provenance" in pages[0]
    assert "Table II" in pages[1]
    assert pages[2].count("Fig. 5") >= 1 and "Fig. 6" in pages[3]


def test_an_error_after_pages_were_saved_leaves_no_file(
    logs: dict[str, LogData], tmp_path: Path
) -> None:
    runs = _runs([logs[n] for n in NAMES])
    with (
        pytest.raises(KeyboardInterrupt),
        SuiteReport(tmp_path, ("pdf", "html"), len(runs), groups=GROUPS) as report,
    ):
        for k in range(4):
            report.add(k, runs[k])
        assert report.drawn == 4
        raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []


def test_a_report_with_a_run_missing_is_an_error(logs: dict[str, LogData], tmp_path: Path) -> None:
    runs = _runs([logs["A"], logs["B"]])
    with SuiteReport(tmp_path, ("pdf",), 2) as report:
        report.add(1, runs[1])
        with pytest.raises(Exception, match=r"run\(s\) \[0\] of the report were never added"):
            report.finish()
    assert list(tmp_path.iterdir()) == []


def test_bench_suite_counts_the_cpu_of_processes_that_outlive_the_command() -> None:
    """The pool's workers are the forkserver's children and outlive ``dynarm run``: their CPU
    time must count (it did not: ``os.times`` counted the command and the processes it waited
    for)."""
    burn = "import time\nt = time.process_time()\nwhile time.process_time() - t < 0.4: pass"
    orphan = f"import subprocess, sys; subprocess.Popen([sys.executable, '-c', {burn!r}])"
    code = (
        "import sys, bench_suite\n"
        "assert bench_suite.become_subreaper()\n"
        f"wall, cpu = bench_suite.wall_and_cpu([sys.executable, '-c', {orphan!r}])\n"
        "print(wall, cpu)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT / "benchmarks",
        capture_output=True,
        check=True,
        text=True,
    ).stdout.split()
    wall, cpu = float(out[0]), float(out[1])
    assert cpu >= 0.35, (wall, cpu)  # the orphan's 0.4 s, after the command ended


def test_an_early_forkserver_is_stopped_while_it_still_imports() -> None:
    """``dynarm run`` starts the pool's forkserver before it validates its input; a bad input or
    a Ctrl-C then must not leave it running (it would import the pipeline for another second
    before it noticed the command's end)."""
    code = (
        "import os, time\n"
        "from multiprocessing import forkserver\n"
        "from dynarm_cli.local_pool import start_forkserver, stop_early_forkserver\n"
        "assert start_forkserver()\n"
        "pid = forkserver._forkserver._forkserver_pid\n"
        "time.sleep(0.2)\n"
        "os.kill(pid, 0)\n"  # running (importing)
        "t = time.perf_counter()\n"
        "stop_early_forkserver()\n"
        "took = time.perf_counter() - t\n"
        "try:\n"
        "    os.kill(pid, 0)\n"
        "except ProcessLookupError:\n"
        "    print('gone', took)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, check=True, text=True, cwd=ROOT
    ).stdout.split()
    assert out[0] == "gone" and float(out[1]) < 0.5


def test_an_interrupt_that_comes_out_of_drawing_ahead_as_another_error_is_raised(
    logs: dict[str, LogData], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A failure of drawing ahead is only a lost guess, but an interrupt turned into another
    error (matplotlib's C code does that) must still stop the command."""
    from dynarm_cli.interrupts import Interrupted
    from dynarm_cli.report import suite_report

    def interrupted_draw(self: SuiteReport) -> None:
        try:
            raise Interrupted(2)
        except Interrupted as exc:
            raise ValueError("Invalid affine transformation matrix") from exc

    monkeypatch.setattr(suite_report.SuiteReport, "_draw_ahead", interrupted_draw)
    runs = _runs([logs["A"], logs["B"]])
    with (
        pytest.raises(ValueError, match="affine"),
        SuiteReport(tmp_path, ("pdf",), 2, groups=("a", "a")) as report,
    ):
        report.add(0, runs[0])
    assert list(tmp_path.iterdir()) == []


def test_a_failure_while_drawing_ahead_leaves_the_drawing_to_finish(
    logs: dict[str, LogData], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from dynarm_cli.report import suite_report

    def broken(self: SuiteReport) -> None:
        raise RuntimeError("a bug in a guess")

    monkeypatch.setattr(suite_report.SuiteReport, "_draw_ahead", broken)
    runs = _runs([logs["A"], logs["B"]])
    with SuiteReport(tmp_path, ("pdf",), 2, groups=("a", "a")) as report:
        report.add(0, runs[0])
        report.add(1, runs[1])
        assert report.drawn == 0
        result = report.finish()
    assert result.files == (tmp_path / "report.pdf",) and "fig6" in result.figures


# --- a flight group (the suite's last group, whose runs dynarm run starts first) ------------

#: The two groups above and a flight plan (Fig. F1, F2), last in report order.
FLY_NAMES = (*NAMES, "fly")
FLY_GROUPS = (*GROUPS, "flight")


@pytest.fixture(scope="module")
def fly_logs(
    logs: dict[str, LogData], tmp_path_factory: pytest.TempPathFactory
) -> dict[str, LogData]:
    """``logs`` and a short flight plan (the shipped swing at 100 Hz)."""
    from dynarm_cli.log import read_log
    from dynarm_cli.pipeline.runs import plan_to_files
    from dynarm_cli.scenario import load_scenario, with_edits

    s = with_edits(load_scenario(ROOT / "scenarios" / "flight_swing.yaml"), {"rate_hz": 100.0})
    plan = plan_to_files(s, tmp_path_factory.mktemp("fly") / "plan").log
    return {**logs, "fly": read_log(plan)}


def _fly_ahead(
    logs: dict[str, LogData], out: Path, order: tuple[int, ...], spy: list[str]
) -> tuple[int, list[str]]:
    """The report of ``FLY_NAMES`` added in ``order``: the figures drawn and the keys of the
    PDF pages saved (``spy``: every page saved) before ``finish``."""
    runs = _runs([logs[n] for n in FLY_NAMES])
    with SuiteReport(out, ("pdf", "html"), len(runs), groups=FLY_GROUPS) as report:
        for k in order:
            report.add(k, runs[k])
        ahead, saved = report.drawn, list(spy)
        report.finish()
    return ahead, saved


@pytest.mark.parametrize(
    ("order", "drawn_ahead", "saved_ahead"),
    [
        # the flight run first (as dynarm run starts it): its figures and pages first, then
        # those of the fig5 group (the figure-eight's last run is drawn in finish)
        (
            (6, 0, 1, 2, 3, 4, 5),
            6,
            ["flight-motion", "flight-actuators", "fig5", "fig6", "fig7", "baselines"],
        ),
        # the flight run in the middle: the fig5 group drawn before its pages can be saved
        (
            (0, 1, 2, 3, 6, 4, 5),
            6,
            ["flight-motion", "flight-actuators", "fig5", "fig6", "fig7", "baselines"],
        ),
        # the figure-eight complete before the fig5 group: its numbers are not known yet
        ((6, 4, 5, 0, 1, 2, 3), 2, ["flight-motion", "flight-actuators"]),
        # the flight run last: in finish, as before
        ((0, 1, 2, 3, 4, 5, 6), 7, []),
    ],
)
def test_a_flight_group_is_drawn_and_saved_ahead_whatever_its_place(
    fly_logs: dict[str, LogData],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    order: tuple[int, ...],
    drawn_ahead: int,
    saved_ahead: list[str],
) -> None:
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    build_report(_runs([fly_logs[n] for n in FLY_NAMES]), tmp_path / "serial")
    spy: list[str] = []
    add_figure = pdf_pages.PdfReport.add_figure

    def saving(self: pdf_pages.PdfReport, drawn: object) -> None:
        spy.append(drawn.planned.spec.key)  # type: ignore[attr-defined]
        add_figure(self, drawn)  # type: ignore[arg-type]

    monkeypatch.setattr(pdf_pages.PdfReport, "add_figure", saving)
    assert _fly_ahead(fly_logs, tmp_path / "ahead", order, spy) == (drawn_ahead, saved_ahead)
    _same_files(tmp_path / "serial", tmp_path / "ahead")


def test_the_flight_pages_saved_first_come_last_in_the_pdf(
    fly_logs: dict[str, LogData], tmp_path: Path
) -> None:
    if PDFTOTEXT is None:
        pytest.skip("pdftotext (poppler-utils) not installed")
    _fly_ahead(fly_logs, tmp_path, (6, 0, 1, 2, 3, 4, 5), [])
    pages = subprocess.run(
        [PDFTOTEXT, str(tmp_path / "report.pdf"), "-"], capture_output=True, check=True, text=True
    ).stdout.split("\f")
    assert "Metrics" in pages[0] and "Table II" in pages[1]
    assert "Fig. 5" in pages[2] and "Fig. F1" in pages[-3] and "Fig. F2" in pages[-2]
    assert pages[-1].strip() == ""  # (pdftotext ends with a form feed)
    assert not any("Fig. F" in p for p in pages[:-3])


@pytest.mark.parametrize(
    ("flies", "drawn_first"), [(None, 0), ((False,) * 6 + (True,), 2), ((False,) * 7, 0)]
)
def test_what_the_caller_knows_of_the_flight_runs_lets_their_figures_be_drawn_first(
    fly_logs: dict[str, LogData],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    flies: tuple[bool, ...] | None,
    drawn_first: int,
) -> None:
    """The flight run in first: its figures are drawn at once only when the other groups are
    known not to fly (without that, a group none of whose runs is in might be a flight group
    before it; with a wrong guess, the figures are drawn later — never wrongly)."""
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    build_report(_runs([fly_logs[n] for n in FLY_NAMES]), tmp_path / "serial")
    runs = _runs([fly_logs[n] for n in FLY_NAMES])
    out = tmp_path / "ahead"
    with SuiteReport(out, ("pdf", "html"), len(runs), groups=FLY_GROUPS, flies=flies) as report:
        report.add(6, runs[6])
        assert report.drawn == drawn_first
        for k in range(6):
            report.add(k, runs[k])
        report.finish()
    _same_files(tmp_path / "serial", out)


def test_the_suite_knows_its_flight_runs() -> None:
    from dynarm_cli.pipeline.suite import flight_runs, load_suite

    runs = load_suite(ROOT / "dynarm_cli" / "data" / "paper_suite.yaml")[1]
    flies = flight_runs(runs)
    assert sum(flies) == 4 and flies[-4:] == [True] * 4
