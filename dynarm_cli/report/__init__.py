"""Report generator: the paper's Figs. 5–9 and Tables II–III, controller comparisons, the
figures of recorded robot runs, metrics and provenance.

Public API:

- :func:`build_report` → :class:`ReportResult`: write ``report.pdf`` and/or ``report.html`` of
  recorded runs of any source (:class:`~dynarm_cli.runs.dataset.Dataset`).
- :func:`render_png`: one figure as a PNG (README images, ``scripts/make_doc_figures.py``).
- :func:`report_logs`: the drawing arrays of the runs (their log views), made in this one place.
- :func:`plan_report`: which figures those arrays give, and what is skipped, without drawing.
- :class:`FigureSpec`, :class:`Skipped`, :class:`ReportError`;
- :class:`HtmlSection`: extra self-contained HTML after the figures (``build_report``'s
  ``extra_sections``, e.g. an embedded animation of the arm).

Importing this package is cheap: matplotlib and Pinocchio are imported inside the functions.
See ``docs/report.md`` for which logs give which figures.
"""

from __future__ import annotations

from dynarm_cli.report.errors import ReportError
from dynarm_cli.report.html_page import HtmlSection
from dynarm_cli.report.render import FORMATS, build_report, render_png, report_logs
from dynarm_cli.report.select import FigureSpec, ReportResult, Skipped, plan_report

__all__ = [
    "FORMATS",
    "FigureSpec",
    "HtmlSection",
    "ReportError",
    "ReportResult",
    "Skipped",
    "build_report",
    "plan_report",
    "render_png",
    "report_logs",
]
