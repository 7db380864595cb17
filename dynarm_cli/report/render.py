"""Build the report: PDF (vector, one figure per page) and one self-contained HTML file.

The report reads recorded runs of any source (:class:`~dynarm_cli.runs.dataset.Dataset`: dynarm
logs, ROS 1 and ROS 2 bags); :func:`report_logs` turns them into the arrays the figures draw, in
this one place. Matplotlib and Pinocchio are imported inside the functions, so importing this module is cheap.
Nothing here prints; every file is written atomically (:func:`dynarm_cli.log.atomic.atomic_write`).
"""

from __future__ import annotations

import html
import io
import os
import re
import textwrap
from collections.abc import Collection, Sequence
from datetime import datetime, timezone
from pathlib import Path
from typing import TYPE_CHECKING

from dynarm_cli import __version__
from dynarm_cli.log.atomic import atomic_write
from dynarm_cli.log.records import LogData
from dynarm_cli.metrics.log_view import log_view
from dynarm_cli.report.errors import ReportError
from dynarm_cli.report.select import (
    PlannedFigure,
    ReportResult,
    Skipped,
    describe_logs,
    plan_report,
)
from dynarm_cli.report.side_by_side import write_side_by_side
from dynarm_cli.report.tables import (
    METRIC_COLUMNS,
    PROVENANCE_COLUMNS,
    Provenance,
    metrics_rows,
    provenance,
)

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from dynarm_cli.model.robot import RobotModel
    from dynarm_cli.report.figures import DrawContext, DrawnFigure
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


def _draw_all(
    planned: Sequence[PlannedFigure], ctx: DrawContext, *, caption: bool
) -> list[DrawnFigure]:
    """Draw every figure that can be drawn; the others go to ``ctx.skipped``."""
    from dynarm_cli.report.figures import CannotDrawError, make_figure

    out = []
    for p in planned:
        try:
            out.append(make_figure(p, ctx, caption=caption))
        except CannotDrawError as exc:
            ctx.skip(p.spec.key, str(exc))
    return out


# ------------------------------------------------------------------------------------------
# PDF


def _cover_page(
    title: str, rows: list[list[str]], prov: Provenance, skipped: Sequence[Skipped]
) -> Figure:
    """First PDF page: title, metrics table, provenance table and the skipped figures."""
    from matplotlib.figure import Figure
    from matplotlib.transforms import Bbox

    def clip(text: str, n: int) -> str:
        return text if len(text) <= n else text[: n - 1] + "…"

    n = len(rows)
    metric_cells = [[clip(c, 34) for c in r] for r in rows]
    prov_cells = [[clip(c, 64) for c in r] for r in prov.rows]
    skip_lines = [
        line
        for s in skipped
        for line in textwrap.wrap(f"• {s.figure}: {s.reason}", 190, subsequent_indent="   ")
    ]
    row_h = 0.2
    heights = [0.75, row_h * (n + 1) + 0.35, row_h * (n + 1) + 0.35]
    if skip_lines:
        heights.append(0.14 * len(skip_lines) + 0.35)
    width = 11.69
    fig = Figure(figsize=(width, max(8.27, sum(heights) + 0.6)))
    top = 1.0 - 0.3 / fig.get_figheight()
    fig.text(0.03, top, title, fontsize=14, fontweight="bold", va="top")
    fig.text(
        0.03,
        top - 0.3 / fig.get_figheight(),
        f"generated by dynarm {prov.dynarm_version} on {prov.date_text} from {n} log(s)",
        fontsize=8,
        va="top",
        color="0.3",
    )
    y = top - heights[0] / fig.get_figheight()

    def table(header: Sequence[str], cells: list[list[str]], label: str, h: float) -> float:
        nonlocal y
        ax_h = (h - 0.3) / fig.get_figheight()
        fig.text(0.03, y, label, fontsize=10, fontweight="bold", va="top")
        ax = fig.add_axes((0.03, y - 0.25 / fig.get_figheight() - ax_h, 0.94, ax_h))
        ax.set_axis_off()
        widths = [max(len(header[c]), *(len(r[c]) for r in cells)) + 2 for c in range(len(header))]
        total = float(sum(widths))
        tab = ax.table(
            cellText=cells,
            colLabels=list(header),
            colWidths=[w / total for w in widths],
            loc="upper left",
            bbox=Bbox.from_bounds(0.0, 0.0, 1.0, 1.0),
            cellLoc="left",
        )
        tab.auto_set_font_size(False)
        tab.set_fontsize(6.5)
        for (r, _c), cell in tab.get_celld().items():
            cell.set_linewidth(0.3)
            if r == 0:
                cell.set_text_props(fontweight="bold")
                cell.set_facecolor("#e8eef5")
        y -= h / fig.get_figheight()
        return y

    table([h for h, _ in METRIC_COLUMNS], metric_cells, "Metrics", heights[1])
    table(PROVENANCE_COLUMNS, prov_cells, "Provenance", heights[2])
    if skip_lines:
        fig.text(0.03, y, "Skipped", fontsize=10, fontweight="bold", va="top")
        fig.text(
            0.03,
            y - 0.25 / fig.get_figheight(),
            "\n".join(skip_lines),
            fontsize=7,
            va="top",
            family="monospace",
        )
    return fig


def _write_pdf(
    path: Path,
    title: str,
    date: datetime,
    cover: Figure,
    figures: Sequence[DrawnFigure],
) -> None:
    """Cover page plus one page per figure (with its caption), vector, with metadata."""
    from matplotlib.backends.backend_pdf import PdfPages

    metadata = {
        "Title": title,
        "Creator": f"dynarm {__version__}",
        "Subject": "Torque-thrust integrated inverse dynamics report",
        "Keywords": " ".join(d.planned.spec.key for d in figures),
        "CreationDate": date,
    }
    with atomic_write(path) as tmp, PdfPages(tmp, metadata=metadata) as pdf:
        pdf.savefig(cover)
        for drawn in figures:
            pdf.savefig(drawn.figure)


# ------------------------------------------------------------------------------------------
# HTML

_CSS = """
:root { color-scheme: light; }
* { box-sizing: border-box; }
body { margin: 0; font: 15px/1.5 system-ui, -apple-system, "Segoe UI", Roboto, sans-serif;
  color: #1b1f24; background: #f6f7f9; }
main { max-width: 1100px; margin: 0 auto; padding: 1rem; }
header p { color: #555; margin-top: 0; }
h1 { font-size: 1.6rem; margin: 0.5rem 0; }
h2 { font-size: 1.25rem; border-bottom: 1px solid #d0d7de; padding-bottom: 0.2rem; }
nav ul { padding-left: 1.2rem; }
figure { margin: 1.5rem 0; background: #fff; border: 1px solid #d0d7de; border-radius: 6px;
  padding: 0.75rem; }
figure svg { display: block; width: 100%; height: auto; }
figcaption { font-size: 0.9rem; margin-top: 0.5rem; }
.table-scroll { overflow-x: auto; -webkit-overflow-scrolling: touch; background: #fff;
  border: 1px solid #d0d7de; border-radius: 6px; }
table { border-collapse: collapse; font-size: 0.85rem; min-width: 100%; }
th, td { padding: 0.3rem 0.55rem; border-bottom: 1px solid #e5e8eb; text-align: left;
  white-space: nowrap; vertical-align: top; }
th { background: #e8eef5; position: sticky; top: 0; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
.incomplete { color: #b00020; font-weight: 600; }
.skipped li { margin: 0.2rem 0; }
code { font-size: 0.85em; word-break: break-all; }
@media (max-width: 600px) { body { font-size: 14px; } main { padding: 0.5rem; }
  figure { padding: 0.4rem; } }
"""

_ID_RE = re.compile(r'\bid="([^"]+)"')
_URL_RE = re.compile(r"url\(#([^)]+)\)")
_HREF_RE = re.compile(r'href="#([^"]+)"')
#: matplotlib's content-hashed ids (clip paths, hatches, ...): a type prefix and 10 hex digits.
_HASHED_ID_RE = re.compile(r"([a-zA-Z]+)[0-9a-f]{10}")


_SIZE_RE = re.compile(r'^<svg([^>]*?) height="([0-9.]+)pt" viewBox="0 0 ([0-9.]+) ([0-9.]+)"')


def svg_markup(drawn: DrawnFigure, prefix: str, label: str) -> str:
    """The figure as inline ``<svg>`` markup without XML prolog or doctype.

    A figure drawn with a caption (for the PDF) is reused: its (frozen) layout is kept, the caption
    hidden and the SVG cropped to the part above it (HTML has its own ``<figcaption>``). Ids
    are prefixed with ``prefix`` so the clip paths and glyphs of several figures in one page
    stay unique.
    """
    fig = drawn.figure
    if drawn.caption is not None:
        drawn.caption.set_visible(False)
    buf = io.StringIO()
    # A fixed salt makes matplotlib's clip-path/glyph ids a pure hash of their content: without it
    # (outside the style context) the ids are salted with a random uuid on every save.
    import matplotlib

    with matplotlib.rc_context({"svg.hashsalt": "dynarm"}):
        fig.savefig(buf, format="svg", metadata={"Date": None, "Creator": f"dynarm {__version__}"})
    text = buf.getvalue()
    start = text.find("<svg")
    text = text[start:] if start >= 0 else text
    if drawn.body_fraction < 1.0:
        frac = drawn.body_fraction

        def crop(m: re.Match[str]) -> str:
            h = float(m.group(2)) * frac
            vb = float(m.group(4)) * frac
            return f'<svg{m.group(1)} height="{h:.2f}pt" viewBox="0 0 {m.group(3)} {vb:.2f}"'

        text = _SIZE_RE.sub(crop, text, count=1)
    # matplotlib hashes a clip rectangle's full-precision bounds into its id, so a 1e-12 change of
    # layout (seen between two builds in one process) changes the id but no printed coordinate:
    # number the hashed ids by first appearance instead.
    numbered: dict[str, str] = {}

    def rename(name: str) -> str:
        m = _HASHED_ID_RE.fullmatch(name)
        if m is not None:
            name = numbered.setdefault(name, f"{m.group(1)}{len(numbered)}")
        return f"{prefix}-{name}"

    text = _ID_RE.sub(lambda m: f'id="{rename(m.group(1))}"', text)
    text = _URL_RE.sub(lambda m: f"url(#{rename(m.group(1))})", text)
    text = _HREF_RE.sub(lambda m: f'href="#{rename(m.group(1))}"', text)
    attrs = f'<svg role="img" aria-label="{html.escape(label, quote=True)}"'
    return attrs + text[len("<svg") :].rstrip() + "\n"


def _esc(text: str) -> str:
    return html.escape(text, quote=True)


def _html_table(header: Sequence[str], rows: list[list[str]], tips: Sequence[str] = ()) -> str:
    """An HTML table in a horizontally scrolling wrapper."""
    head = "".join(
        f'<th scope="col" title="{_esc(tips[k])}">{_esc(h)}</th>' if k < len(tips) else
        f'<th scope="col">{_esc(h)}</th>'
        for k, h in enumerate(header)
    )  # fmt: skip
    body = []
    for row in rows:
        cells = []
        for c in row:
            numeric = bool(re.fullmatch(r"[-+0-9.–/ ]+", c)) and any(ch.isdigit() for ch in c)
            cls = (
                ' class="num"'
                if numeric
                else (' class="incomplete"' if c.startswith("incomplete") else "")
            )
            cells.append(f"<td{cls}>{_esc(c)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return (
        '<div class="table-scroll"><table>\n<thead><tr>' + head + "</tr></thead>\n<tbody>\n"
        + "\n".join(body) + "\n</tbody></table></div>\n"
    )  # fmt: skip


def _figure_number(key: str) -> str:
    """``"fig5-2"`` → ``"Fig. 5-2"``, ``"baselines"`` → ``"Baselines"``."""
    return key.replace("fig", "Fig. ", 1) if key.startswith("fig") else key.capitalize()


def _write_html(
    path: Path,
    title: str,
    rows: list[list[str]],
    prov: Provenance,
    figures: Sequence[DrawnFigure],
    skipped: Sequence[Skipped],
    animation: Path | None = None,
) -> None:
    """One self-contained HTML file: inline SVG figures, metrics, skipped list, provenance;
    written to ``path`` directly (the caller's temporary file). ``animation``: a GIF / MP4
    embedded after the figures (:func:`animation_html`)."""
    parts = [
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n',
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n',
        f'<meta name="generator" content="dynarm {_esc(__version__)}">\n',
        f"<title>{_esc(title)}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n<main>\n",
        f"<header><h1>{_esc(title)}</h1><p>generated by dynarm {_esc(prov.dynarm_version)} "
        f"on {_esc(prov.date_text)} from {len(rows)} log(s)</p></header>\n",
        '<nav aria-label="contents"><ul>'
        '<li><a href="#metrics">Metrics</a></li>'
        + "".join(
            f'<li><a href="#{_esc(d.planned.spec.key)}">'
            f"{_esc(_figure_number(d.planned.spec.key))}: {_esc(d.planned.spec.title)}</a></li>"
            for d in figures
        )
        + ('<li><a href="#skipped">Skipped</a></li>' if skipped else "")
        + '<li><a href="#provenance">Provenance</a></li></ul></nav>\n',
        '<section id="metrics"><h2>Metrics</h2>\n',
        _html_table([h for h, _ in METRIC_COLUMNS], rows, [t for _, t in METRIC_COLUMNS]),
        '</section>\n<section id="figures"><h2>Figures</h2>\n',
    ]
    for drawn in figures:
        spec = drawn.planned.spec
        key = spec.key
        parts.append(
            f'<figure id="{_esc(key)}">\n{svg_markup(drawn, key, spec.title)}'
            f"<figcaption><strong>{_esc(_figure_number(key))}: {_esc(spec.title)}.</strong> "
            f"{_esc(spec.caption)}</figcaption>\n</figure>\n"
        )
    parts.append("</section>\n")
    if animation is not None:
        from dynarm_cli.report.animation import animation_html

        parts.append(animation_html(animation))
    if skipped:
        parts.append('<section id="skipped" class="skipped"><h2>Skipped</h2><ul>\n')
        parts.extend(
            f"<li><strong>{_esc(s.figure)}</strong>: {_esc(s.reason)}</li>\n" for s in skipped
        )
        parts.append("</ul></section>\n")
    parts.append(
        '<section id="provenance"><h2>Provenance</h2>\n<dl>'
        f"<dt>report date</dt><dd>{_esc(prov.date_text)}</dd>"
        f"<dt>report made by</dt><dd>dynarm {_esc(prov.dynarm_version)}</dd></dl>\n"
    )
    parts.append(_html_table(PROVENANCE_COLUMNS, prov.rows))
    parts.append("</section>\n</main>\n</body>\n</html>\n")
    path.write_text("".join(parts), encoding="utf-8")


# ------------------------------------------------------------------------------------------
# public


def build_report(
    runs: Sequence[Dataset],
    out_dir: Path,
    formats: Collection[str] = ("pdf", "html"),
    title: str | None = None,
    *,
    robot: RobotModel | None = None,
    animation: Path | None = None,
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
        animation: a GIF or MP4 (``dynarm animate``) the HTML embeds after the figures.

    Returns:
        The files written, the keys of the drawn figures and what was skipped and why.

    Raises:
        ReportError: an unknown format, no logs, or no figure at all can be drawn.
    """
    from dynarm_cli.report.figures import DrawContext, report_style

    fmts = _formats(formats)
    logs = report_logs(runs, robot)
    planned, skipped = _plan(logs)
    title = title or DEFAULT_TITLE
    date = report_date()
    infos = describe_logs(logs)
    rows = metrics_rows(infos)
    prov = provenance(infos, date)
    ctx = DrawContext(skipped=list(skipped))
    files: dict[str, Path] = {}
    out_dir = Path(out_dir)
    with report_style():
        # One drawing serves both formats: the PDF pages carry the caption, the HTML reuses the
        # laid-out figure with the caption hidden.
        drawn = _draw_all(planned, ctx, caption="pdf" in fmts)
        if not drawn:
            why = "; ".join(f"{s.figure}: {s.reason}" for s in ctx.skipped)
            raise ReportError(f"no figure can be drawn from the {len(logs)} log(s) ({why})")
        if "pdf" in fmts:
            files["pdf"] = out_dir / FORMATS["pdf"]
        if "html" in fmts:
            files["html"] = out_dir / FORMATS["html"]

        def pdf() -> None:
            cover = _cover_page(title, rows, prov, ctx.skipped)
            _write_pdf(files["pdf"], title, date, cover, drawn)

        def html(target: Path) -> None:
            _write_html(target, title, rows, prov, drawn, ctx.skipped, animation)

        if len(files) == 2:  # the HTML's SVG rendered in a forked process beside the PDF
            write_side_by_side(html, files["html"], pdf)
        elif "pdf" in files:
            pdf()
        else:
            with atomic_write(files["html"]) as tmp:
                html(tmp)
    return ReportResult(
        files=tuple(files[f] for f in fmts),
        figures=tuple(d.planned.spec.key for d in drawn),
        skipped=tuple(ctx.skipped),
    )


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
    from dynarm_cli.report.figures import CannotDrawError, DrawContext, make_figure, report_style

    planned, skipped = _plan(report_logs(runs, robot))
    match = [p for p in planned if p.spec.key == fig_key]
    if not match:
        keys = ", ".join(p.spec.key for p in planned)
        raise ReportError(f"the logs give no figure {fig_key!r} (they give: {keys})")
    ctx = DrawContext(skipped=list(skipped))
    with report_style():
        try:
            drawn = make_figure(match[0], ctx)
        except CannotDrawError as exc:
            raise ReportError(f"{fig_key}: {exc}") from exc
        with atomic_write(Path(path)) as tmp:
            drawn.figure.savefig(tmp, format="png", dpi=dpi, facecolor="white")
    return ReportResult(files=(Path(path),), figures=(fig_key,), skipped=tuple(ctx.skipped))
