"""Build the report: PDF (vector, one figure per page) and one self-contained HTML file.

The report reads recorded runs of any source (:class:`~dynarm_cli.runs.dataset.Dataset`: dynarm
logs, ROS 1 and ROS 2 bags); :func:`report_logs` turns them into the arrays the figures draw, in
this one place (and :func:`~dynarm_cli.report.recorded.recorded_run` adds what only a bag has:
topic timing, raw solve times, the ID check). Matplotlib and Pinocchio are imported inside the
functions, so importing this module is cheap. Nothing here prints; every file is written
atomically (:func:`dynarm_cli.log.atomic.atomic_write`); the pages are in
:mod:`~dynarm_cli.report.pdf_pages` and :mod:`~dynarm_cli.report.html_page`.
"""

from __future__ import annotations

import os
from collections.abc import Collection, Sequence
from datetime import datetime, timezone
from pathlib import Path
from typing import TYPE_CHECKING

from dynarm_cli.log.atomic import atomic_write
from dynarm_cli.log.records import LogData
from dynarm_cli.metrics.log_view import log_view
from dynarm_cli.report.errors import ReportError
from dynarm_cli.report.html_page import HtmlSection
from dynarm_cli.report.select import (
    PlannedFigure,
    ReportResult,
    Skipped,
    plan_report,
)

if TYPE_CHECKING:
    from dynarm_cli.model.robot import RobotModel
    from dynarm_cli.report.figures import DrawContext
    from dynarm_cli.runs.dataset import Dataset

#: Output formats :func:`build_report` writes, and their file names.
FORMATS: dict[str, str] = {"pdf": "report.pdf", "html": "report.html"}
#: Title of a report when none is given.
DEFAULT_TITLE = "dynarm report"


def _formats(formats: Collection[str]) -> list[str]:
    """Requested formats, deduplicated in order; raise :class:`ReportError` for unknown ones."""
    if isinstance(formats, str):
        formats = (formats,)
    out: list[str] = []
    for f in formats:
        name = str(f).lower()
        if name not in FORMATS:
            raise ReportError(f"unknown report format {f!r} (allowed: {', '.join(FORMATS)})")
        if name not in out:
            out.append(name)
    if not out:
        raise ReportError(f"no report format given (allowed: {', '.join(FORMATS)})")
    return out


def report_date() -> datetime:
    """Now (UTC, whole seconds), or ``SOURCE_DATE_EPOCH`` when set (reproducible builds)."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH", "")
    if epoch.isdigit():
        return datetime.fromtimestamp(int(epoch), tz=timezone.utc)
    return datetime.now(timezone.utc).replace(microsecond=0)


def report_logs(runs: Sequence[Dataset], robot: RobotModel | None = None) -> list[LogData]:
    """The drawing arrays of each run: its :func:`~dynarm_cli.metrics.log_view.log_view`.

    A run read from a dynarm log (on its own steps) is drawn from that log itself: its scenario,
    robot and limits, whatever ``robot`` is. Any other run (a bag) is drawn with the joint names,
    limits and FK of ``robot`` (``None``: the run's own names, no limits, no FK).

    Raises:
        ReportError: no runs.
    """
    if not runs:
        raise ReportError("no logs given: a report needs at least one plan or sim log")
    return [log_view(run, None if run.log is not None else robot) for run in runs]


def _plan(logs: Sequence[LogData]) -> tuple[list[PlannedFigure], list[Skipped]]:
    """Figures to draw, or :class:`ReportError` when there is none."""
    planned, skipped = plan_report(logs)
    if not planned:
        why = "; ".join(f"{s.figure}: {s.reason}" for s in skipped) or "no usable log"
        raise ReportError(f"no figure can be drawn from the {len(logs)} log(s) ({why})")
    return planned, skipped


# ------------------------------------------------------------------------------------------
# public


def _context(
    runs: Sequence[Dataset],
    logs: Sequence[LogData],
    robot: RobotModel | None,
    skipped: list[Skipped],
) -> DrawContext:
    """The drawing context, with the bag-only data of each recorded robot run."""
    from dynarm_cli.report.figures import DrawContext
    from dynarm_cli.report.recorded import recorded_run
    from dynarm_cli.report.select import recorded_format

    ctx = DrawContext(skipped=skipped)
    for run, log in zip(runs, logs, strict=True):
        if recorded_format(log):
            ctx.recorded[id(log)] = recorded_run(run, robot)
    return ctx


def build_report(
    runs: Sequence[Dataset],
    out_dir: Path,
    formats: Collection[str] = ("pdf", "html"),
    title: str | None = None,
    *,
    robot: RobotModel | None = None,
    extra_sections: Sequence[HtmlSection] = (),
) -> ReportResult:
    """Draw every figure the runs allow and write ``report.pdf`` and/or ``report.html``.

    Args:
        runs: recorded runs of any source, loaded through :mod:`dynarm_cli.runs` (dynarm plan
            and sim logs, robot bags; see :mod:`dynarm_cli.report.select` for which figures they
            give).
        out_dir: directory to write into (created when missing).
        formats: any of ``"pdf"``, ``"html"``.
        title: report title (default :data:`DEFAULT_TITLE`).
        robot: robot model of the bags among ``runs`` (see :func:`report_logs`).
        extra_sections: more HTML content after the figures (e.g. an embedded animation of
            the arm; :class:`~dynarm_cli.report.html_page.HtmlSection`); the PDF ignores it.

    Returns:
        The files written, the keys of the drawn figures and what was skipped and why.

    Raises:
        ReportError: an unknown format, no logs, or no figure at all can be drawn.
    """
    from dynarm_cli.report.suite_report import SuiteReport

    with SuiteReport(
        out_dir, formats, len(runs), title=title, robot=robot, extra_sections=extra_sections
    ) as report:
        for k, run in enumerate(runs):
            report.add(k, run)
        return report.finish()


def render_png(
    fig_key: str,
    runs: Sequence[Dataset],
    path: Path,
    dpi: int = 150,
    *,
    robot: RobotModel | None = None,
) -> ReportResult:
    """Draw one figure of the report of ``runs`` as a PNG (e.g. for the README).

    Args:
        fig_key: a figure key of the report (``"fig6"``, ``"fig9"``, ``"fig5-2"``, ...).
        runs: the runs the report would be built from (as :func:`build_report` takes them).
        path: PNG file to write (atomically).
        dpi: resolution [dots per inch].
        robot: robot model of the bags among ``runs`` (see :func:`report_logs`).

    Raises:
        ReportError: the runs give no figure ``fig_key`` (the message lists the ones they give).
    """
    from dynarm_cli.report.figures import CannotDrawError, make_figure, report_style

    logs = report_logs(runs, robot)
    planned, skipped = _plan(logs)
    match = [p for p in planned if p.spec.key == fig_key]
    if not match:
        keys = ", ".join(p.spec.key for p in planned)
        raise ReportError(f"the logs give no figure {fig_key!r} (they give: {keys})")
    ctx = _context(runs, logs, robot, list(skipped))
    with report_style():
        try:
            drawn = make_figure(match[0], ctx)
        except CannotDrawError as exc:
            raise ReportError(f"{fig_key}: {exc}") from exc
        with atomic_write(Path(path)) as tmp:
            drawn.figure.savefig(tmp, format="png", dpi=dpi, facecolor="white")
    return ReportResult(files=(Path(path),), figures=(fig_key,), skipped=tuple(ctx.skipped))
