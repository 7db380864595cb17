"""A report drawn while its runs finish: ``dynarm run`` draws the figures of the runs that are
done while the other runs are still in the worker pool.

:class:`SuiteReport` takes the runs one by one (:meth:`SuiteReport.add`, in any order) and
writes the report when the last one is in (:meth:`SuiteReport.finish`). Given each run's
*group* (``groups``: runs of one task share a label, as :mod:`~dynarm_cli.report.select`
groups their logs), it draws the figures of each group as soon as its runs are all in and its
figures' numbers are known (the groups before it in its series are in), and saves their PDF
pages once they lead the pages' save order (:func:`~dynarm_cli.report.pdf_pages.save_order`:
the flight figures first, which ``dynarm run`` starts first). Drawing ahead is a guess checked at the
end: :meth:`SuiteReport.finish` plans the report from every run, as
:func:`~dynarm_cli.report.render.build_report` would, and reuses a figure drawn ahead only when
its plan — spec, number, kind and logs — is the final one; anything else is drawn (and the PDF
written) again. The files are then the same whenever and in whatever order the runs finished:
every figure is a function of its plan and logs alone, and the PDF pages are always saved in
one order (:class:`~dynarm_cli.report.pdf_pages.PdfReport`).

Without ``groups`` nothing is drawn ahead (:func:`~dynarm_cli.report.render.build_report`).
"""

from __future__ import annotations

from collections.abc import Collection, Hashable, Sequence
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING

from dynarm_cli.interrupts import interrupt_in_chain, received_signal
from dynarm_cli.log.atomic import atomic_write, check_replaceable, commit, create_temp, discard
from dynarm_cli.metrics.log_view import log_view
from dynarm_cli.report.errors import ReportError
from dynarm_cli.report.flight_select import is_flight
from dynarm_cli.report.flight_tables import flight_table
from dynarm_cli.report.html_page import HtmlSection, write_html
from dynarm_cli.report.paper_tables import TextTable, table_ii, table_iii
from dynarm_cli.report.pdf_pages import (
    PdfReport,
    cover_page,
    save_order,
    tables_page,
    write_pdf,
)
from dynarm_cli.report.render import DEFAULT_TITLE, FORMATS, _formats, report_date
from dynarm_cli.report.select import (
    PlannedFigure,
    ReportResult,
    Skipped,
    describe_log,
    describe_logs,
    plan_indexed,
    plan_report,
    recorded_format,
)
from dynarm_cli.report.side_by_side import write_side_by_side
from dynarm_cli.report.tables import metrics_rows, provenance

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from dynarm_cli.log.records import LogData
    from dynarm_cli.model.robot import RobotModel
    from dynarm_cli.report.figures import DrawContext, DrawnFigure
    from dynarm_cli.runs.dataset import Dataset

__all__ = ["SuiteReport"]

#: What makes two planned figures the same drawing: spec (key, title, caption, number), kind
#: and the logs (1-based index, identity of the log view).
_Signature = tuple[object, ...]


def _signature(p: PlannedFigure) -> _Signature:
    return (p.spec, p.kind, tuple((info.index, id(info.log)) for info in p.logs))


class SuiteReport:
    """The report of ``n_runs`` runs, written to ``out_dir`` once all of them are added.

    Args:
        out_dir: directory of ``report.pdf`` / ``report.html`` (created when missing).
        formats: any of ``"pdf"``, ``"html"`` (checked here, before any run is added).
        n_runs: number of runs; :meth:`add` takes indices ``0 .. n_runs - 1``.
        title: report title (default: :data:`~dynarm_cli.report.render.DEFAULT_TITLE`).
        robot: robot model of bags among the runs (see
            :func:`~dynarm_cli.report.render.report_logs`).
        extra_sections: HTML content after the figures.
        groups: a label per run (equal labels: one figure group); ``None``: nothing is drawn
            before :meth:`finish`.
        flies: whether each run is a flight run, as the caller knows it before the run is in
            (:func:`~dynarm_cli.pipeline.suite.flight_runs`); ``None``: learnt from each log
            as it is added (a group none of whose runs is in then holds back the figures after
            it). A wrong guess costs only time (checked in :meth:`finish`).

    Use as a context manager: leaving the block by an exception removes the PDF written so far.

    Raises:
        ReportError: an unknown format.
    """

    def __init__(
        self,
        out_dir: Path,
        formats: Collection[str],
        n_runs: int,
        *,
        title: str | None = None,
        robot: RobotModel | None = None,
        extra_sections: Sequence[HtmlSection] = (),
        groups: Sequence[Hashable] | None = None,
        flies: Sequence[bool] | None = None,
    ) -> None:
        self._fmts = _formats(formats)
        self._out = Path(out_dir)
        self._title = title or DEFAULT_TITLE
        self._date = report_date()
        self._robot = robot
        self._extra = tuple(extra_sections)
        self._runs: list[Dataset | None] = [None] * n_runs
        self._views: list[LogData | None] = [None] * n_runs
        self._groups = list(groups) if groups is not None and len(groups) == n_runs else None
        #: The groups whose figures were drawn ahead (all of their runs in, numbers known).
        self._known: set[Hashable] = set()
        #: The groups whose PDF pages were saved ahead (they lead the pages' save order).
        self._ready: set[Hashable] = set()
        #: Whether each run is a flight run (its figures' pages are saved first): from
        #: ``flies``, else from its log once added (None: not known yet).
        self._flies: list[bool | None] = (
            [bool(f) for f in flies]
            if flies is not None and len(flies) == n_runs
            else [None] * n_runs
        )
        self._ctx: DrawContext | None = None
        #: Each drawn plan: the figure (None: it cannot be drawn) and the panels it skipped.
        self._drawn: dict[_Signature, tuple[DrawnFigure | None, list[Skipped]]] = {}
        self._pdf: PdfReport | None = None
        self._pdf_tmp: Path | None = None
        #: Plans whose PDF pages are saved (a figure that cannot be drawn has none), in order.
        self._saved: list[_Signature] = []
        self._pdf_valid = True

    def __enter__(self) -> SuiteReport:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self._pdf_tmp is not None:
            discard(self._pdf_tmp)
            self._pdf_tmp = None

    @property
    def drawn(self) -> int:
        """Number of figure plans drawn so far (ahead of :meth:`finish`, before it runs)."""
        return len(self._drawn)

    def prepare(self) -> None:
        """Import the drawing code (matplotlib, the figures); the first :meth:`add` does
        otherwise."""
        if self._ctx is None:
            from dynarm_cli.report.figures import DrawContext

            self._ctx = DrawContext()

    def add(self, index: int, run: Dataset) -> None:
        """Take run ``index``; draw the figures of the groups it completes (unless it is the
        last run)."""
        from dynarm_cli.report.recorded import recorded_run

        self.prepare()
        assert self._ctx is not None
        view = log_view(run, None if run.log is not None else self._robot)
        self._runs[index], self._views[index] = run, view
        if self._flies[index] is None:
            self._flies[index] = is_flight(describe_log(view, index + 1))
        if recorded_format(view):
            self._ctx.recorded[id(view)] = recorded_run(run, self._robot)
        # The last run's figures are drawn by finish(), beside the HTML's renderer (a forked
        # process renders their SVG while this one saves their PDF pages).
        if self._groups is not None and any(v is None for v in self._views):
            try:
                self._draw_ahead()
            except Exception as exc:  # a guess never decides the outcome: finish() draws again
                if interrupt_in_chain(exc) is not None or received_signal() is not None:
                    raise  # an interrupt that came out as another error (matplotlib's C code)
                self._groups = None

    # --------------------------------------------------------------------------------------

    def _draw_ahead(self) -> None:
        """Draw the figures of the groups all of whose runs are in and whose figures' numbers
        are known, and save the PDF pages of those that lead the pages' save order
        (:func:`~dynarm_cli.report.pdf_pages.save_order`: the flight groups, then the others,
        each in report order)."""
        assert self._groups is not None
        order = list(dict.fromkeys(self._groups))
        flies: dict[Hashable, bool | None] = dict.fromkeys(order)  # None: not known yet
        complete = set(order)
        for view, g, k_flies in zip(self._views, self._groups, self._flies, strict=True):
            if view is None:
                complete.discard(g)
            if k_flies is not None:
                flies[g] = bool(flies[g]) or k_flies
        # A figure's number and key depend on those of the groups before it in its series
        # (flight figures: Fig. F1, ...; the others: Fig. 5-9, S1, R1, ...).
        known = {
            g
            for n, g in enumerate(order)
            if g in complete
            and all(h in complete or flies[h] not in (None, flies[g]) for h in order[:n])
        }
        indexed = [
            (k, v)
            for k, (v, g) in enumerate(zip(self._views, self._groups, strict=True), start=1)
            if v is not None and g in known
        ]
        # The pages saved: those of the flight groups, then (once every group is known, so that
        # none of them can be a flight group still) the others, up to a group not in.
        ready: set[Hashable] = set()
        for g in [g for g in order if flies[g]] + [g for g in order if not flies[g]]:
            if g not in known or (not flies[g] and None in flies.values()):
                break
            ready.add(g)
        if known <= self._known and ready <= self._ready:
            return
        self._known, self._ready = known, ready
        planned, _ = plan_indexed(indexed)
        drawings = [self._draw(p) for p in planned]
        if "pdf" not in self._fmts:
            return
        first = [
            i for i in save_order([p.kind for p in planned]) if self._group(planned[i]) in ready
        ]
        self._save_pages([planned[i] for i in first], [drawings[i] for i in first])

    def _group(self, p: PlannedFigure) -> Hashable:
        """The group of the runs ``p`` is drawn from."""
        assert self._groups is not None
        return self._groups[p.logs[0].index - 1] if p.logs else None

    def _draw(self, p: PlannedFigure) -> tuple[DrawnFigure | None, list[Skipped]]:
        """The drawing of ``p`` (drawn once)."""
        from dynarm_cli.report.figures import CannotDrawError, make_figure, report_style

        sig = _signature(p)
        if sig in self._drawn:
            return self._drawn[sig]
        assert self._ctx is not None
        self._ctx.skipped = []  # the panels this figure skips
        drawn: DrawnFigure | None = None
        with report_style():
            try:
                drawn = make_figure(p, self._ctx, caption="pdf" in self._fmts)
            except CannotDrawError as exc:
                self._ctx.skip(p.spec.key, str(exc))
        self._drawn[sig] = (drawn, list(self._ctx.skipped))
        return self._drawn[sig]

    def _save_pages(
        self,
        planned: Sequence[PlannedFigure],
        drawings: Sequence[tuple[DrawnFigure | None, list[Skipped]]],
    ) -> None:
        """Save the PDF pages of ``planned`` beyond those saved, when the saved ones lead it."""
        from dynarm_cli.report.figures import report_style

        sigs = [_signature(p) for p in planned]
        if not self._pdf_valid or sigs[: len(self._saved)] != self._saved:
            self._pdf_valid = False  # finish() writes the PDF again
            return
        if self._pdf is None:
            path = self._out / FORMATS["pdf"]
            check_replaceable(path)
            self._pdf_tmp = create_temp(path)
            self._pdf = PdfReport(self._pdf_tmp, self._title, self._date)
        with report_style():
            new = len(self._saved)
            for sig, (drawn, _) in zip(sigs[new:], drawings[new:], strict=True):
                if drawn is not None:  # (the SVG is left to the HTML's forked renderer)
                    self._pdf.add_figure(drawn)
                self._saved.append(sig)

    # --------------------------------------------------------------------------------------

    def finish(self) -> ReportResult:
        """Write the report of every run added.

        Returns:
            The files written, the keys of the drawn figures and what was skipped and why.

        Raises:
            ReportError: no runs, a run not added, or no figure at all can be drawn.
        """
        from dynarm_cli.report.figures import report_style

        if not self._views:
            raise ReportError("no logs given: a report needs at least one plan or sim log")
        missing = [k for k, v in enumerate(self._views) if v is None]
        if missing:
            raise ReportError(f"run(s) {missing} of the report were never added")
        logs: list[LogData] = [v for v in self._views if v is not None]
        planned, skipped = plan_report(logs)
        if not planned:
            why = "; ".join(f"{s.figure}: {s.reason}" for s in skipped) or "no usable log"
            raise ReportError(f"no figure can be drawn from the {len(logs)} log(s) ({why})")
        infos = describe_logs(logs)
        rows = metrics_rows(infos)
        prov = provenance(infos, self._date)
        tables: list[TextTable] = table_ii(infos)
        weights = table_iii(infos)
        if weights is not None:
            tables.append(weights)
        flight = flight_table(infos)  # the flight runs' must-show numbers (report/flight_tables.py)
        if flight is not None:
            tables.append(flight)
        self.prepare()
        drawings = [self._draw(p) for p in planned]
        all_skipped = list(skipped)
        for _, skips in drawings:
            all_skipped.extend(s for s in skips if s not in all_skipped)
        drawn = [d for d, _ in drawings if d is not None]
        if not drawn:
            why = "; ".join(f"{s.figure}: {s.reason}" for s in all_skipped)
            raise ReportError(f"no figure can be drawn from the {len(logs)} log(s) ({why})")
        files = {f: self._out / FORMATS[f] for f in self._fmts}

        def pdf() -> None:
            pages = [cover_page(self._title, rows, prov, all_skipped)]
            if tables:
                pages.append(tables_page(tables))
            self._write_pdf(files["pdf"], planned, drawings, pages, drawn)

        def html(target: Path) -> None:
            write_html(target, self._title, rows, prov, tables, drawn, all_skipped, self._extra)

        with report_style():
            if len(files) == 2:  # the HTML's SVG rendered in a forked process beside the PDF
                write_side_by_side(html, files["html"], pdf)
            elif "pdf" in files:
                pdf()
            else:
                with atomic_write(files["html"]) as tmp:
                    html(tmp)
        return ReportResult(
            files=tuple(files[f] for f in self._fmts),
            figures=tuple(d.planned.spec.key for d in drawn),
            skipped=tuple(all_skipped),
        )

    def _write_pdf(
        self,
        path: Path,
        planned: Sequence[PlannedFigure],
        drawings: Sequence[tuple[DrawnFigure | None, list[Skipped]]],
        pages: Sequence[Figure],
        drawn: Sequence[DrawnFigure],
    ) -> None:
        """Complete the PDF whose leading pages are saved, or write it anew."""
        first = save_order([p.kind for p in planned])
        sigs = [_signature(planned[i]) for i in first]
        n = len(self._saved)
        if self._pdf is None or self._pdf_tmp is None or sigs[:n] != self._saved:
            if self._pdf_tmp is not None:
                discard(self._pdf_tmp)
                self._pdf, self._pdf_tmp = None, None
            write_pdf(path, self._title, self._date, pages, drawn)
            return
        tmp = self._pdf_tmp
        for i in first[n:]:
            d = drawings[i][0]
            if d is not None:
                self._pdf.add_figure(d)
        if not self._pdf.finish(pages, [d.planned.spec.key for d in drawn]):
            self._pdf, self._pdf_tmp = None, None
            discard(tmp)
            write_pdf(path, self._title, self._date, pages, drawn)
            return
        commit(tmp, path)
        self._pdf, self._pdf_tmp = None, None
