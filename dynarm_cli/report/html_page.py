"""The HTML report: one self-contained page (inline SVG figures, tables, no scripts).

Its body never scrolls sideways: figures scale to the page width, tables wider than a narrow
window scroll inside their own box, and at 1280 px every table fits. ``extra_sections``
(:class:`HtmlSection`) is the slot for content beyond the figures, e.g. an embedded animation.
"""

from __future__ import annotations

import html
import io
import re
from collections.abc import Collection, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from dynarm_cli import __version__
from dynarm_cli.report.paper_tables import TextTable
from dynarm_cli.report.select import Skipped
from dynarm_cli.report.tables import METRIC_COLUMNS, PROVENANCE_COLUMNS, Provenance

if TYPE_CHECKING:
    from dynarm_cli.report.figures import DrawnFigure

_CSS = """
:root { color-scheme: light; }
* { box-sizing: border-box; }
body { margin: 0; font: 15px/1.5 system-ui, -apple-system, "Segoe UI", Roboto, sans-serif;
  color: #1b1f24; background: #f6f7f9; }
main { max-width: 1240px; margin: 0 auto; padding: 1rem; }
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
table { border-collapse: collapse; font-size: 0.8rem; min-width: 100%; }
th, td { padding: 0.25rem 0.45rem; border-bottom: 1px solid #e5e8eb; text-align: left;
  white-space: nowrap; vertical-align: top; }
th { background: #e8eef5; position: sticky; top: 0; white-space: normal; min-width: 3.5em; }
td.wrap { white-space: normal; overflow-wrap: anywhere; min-width: 8em; }
.table-note { font-size: 0.8rem; color: #555; margin: 0.3rem 0 0; }
h3 { font-size: 1rem; margin: 1rem 0 0.4rem; }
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

    try:
        with matplotlib.rc_context({"svg.hashsalt": "dynarm"}):
            fig.savefig(
                buf, format="svg", metadata={"Date": None, "Creator": f"dynarm {__version__}"}
            )
    finally:
        if drawn.caption is not None:  # the PDF page, if saved after this, keeps its caption
            drawn.caption.set_visible(True)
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


def figure_svg(drawn: DrawnFigure) -> str:
    """The HTML markup of a report figure (:func:`svg_markup` with its key as the id prefix),
    rendered once: kept in ``drawn.svg``."""
    if drawn.svg is None:
        spec = drawn.planned.spec
        drawn.svg = svg_markup(drawn, spec.key, spec.title)
    return drawn.svg


def _esc(text: str) -> str:
    return html.escape(text, quote=True)


def _html_table(
    header: Sequence[str],
    rows: Sequence[Sequence[str]],
    tips: Sequence[str] = (),
    *,
    wrap: Collection[int] = (),
    cell_tips: dict[tuple[int, int], str] | None = None,
) -> str:
    """An HTML table in a horizontally scrolling wrapper; cells of the columns ``wrap`` may
    break (long file names), ``cell_tips[(row, column)]`` is a cell's hover text."""
    head = "".join(
        f'<th scope="col" title="{_esc(tips[k])}">{_esc(h)}</th>' if k < len(tips) else
        f'<th scope="col">{_esc(h)}</th>'
        for k, h in enumerate(header)
    )  # fmt: skip
    body = []
    for r, row in enumerate(rows):
        cells = []
        for k, c in enumerate(row):
            numeric = bool(re.fullmatch(r"[-+0-9.–/ ]+", c)) and any(ch.isdigit() for ch in c)
            cls = (
                ' class="num"'
                if numeric
                else (
                    ' class="incomplete"'
                    if c.startswith("incomplete")
                    else (' class="wrap"' if k in wrap else "")
                )
            )
            tip = (cell_tips or {}).get((r, k))
            title = f' title="{_esc(tip)}"' if tip else ""
            cells.append(f"<td{cls}{title}>{_esc(c)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return (
        '<div class="table-scroll"><table>\n<thead><tr>' + head + "</tr></thead>\n<tbody>\n"
        + "\n".join(body) + "\n</tbody></table></div>\n"
    )  # fmt: skip


@dataclass(frozen=True)
class HtmlSection:
    """Extra content of the HTML report, e.g. an embedded animation of the arm.

    Attributes:
        key: HTML id of the section (unique in the page, not a figure key).
        title: heading, also the entry in the contents.
        html: the section's body, self-contained markup (inline ``<video>`` / ``<img>`` with
            ``data:`` URIs, no external files).
    """

    key: str
    title: str
    html: str


def _text_table(table: TextTable) -> str:
    """A :class:`TextTable` as a captioned HTML table."""
    note = f'<p class="table-note">{_esc(table.note)}</p>\n' if table.note else ""
    return (
        f'<section id="{_esc(table.key)}"><h3>{_esc(table.title)}</h3>\n'
        + _html_table(table.header, table.rows)
        + note
        + "</section>\n"
    )


def write_html(
    path: Path,
    title: str,
    rows: list[list[str]],
    prov: Provenance,
    tables: Sequence[TextTable],
    figures: Sequence[DrawnFigure],
    skipped: Sequence[Skipped],
    extra_sections: Sequence[HtmlSection] = (),
) -> None:
    """One self-contained HTML file: metrics, Tables II/III, inline SVG figures, any
    ``extra_sections`` (after the figures), skipped list, provenance. Written to ``path``
    directly: the caller passes its temporary file (:mod:`dynarm_cli.report.side_by_side`)."""
    contents = (
        '<li><a href="#metrics">Metrics</a></li>'
        + "".join(f'<li><a href="#{_esc(t.key)}">{_esc(t.title)}</a></li>' for t in tables)
        + "".join(
            f'<li><a href="#{_esc(d.planned.spec.key)}">'
            f"{_esc(d.planned.spec.number)}: {_esc(d.planned.spec.title)}</a></li>"
            for d in figures
        )
        + "".join(f'<li><a href="#{_esc(x.key)}">{_esc(x.title)}</a></li>' for x in extra_sections)
        + ('<li><a href="#skipped">Skipped</a></li>' if skipped else "")
        + '<li><a href="#provenance">Provenance</a></li>'
    )
    parts = [
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n',
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n',
        f'<meta name="generator" content="dynarm {_esc(__version__)}">\n',
        f"<title>{_esc(title)}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n<main>\n",
        f"<header><h1>{_esc(title)}</h1><p>generated by dynarm {_esc(prov.dynarm_version)} "
        f"on {_esc(prov.date_text)} from {len(rows)} log(s)</p></header>\n",
        f'<nav aria-label="contents"><ul>{contents}</ul></nav>\n',
        '<section id="metrics"><h2>Metrics</h2>\n',
        _html_table([h for h, _ in METRIC_COLUMNS], rows, [t for _, t in METRIC_COLUMNS]),
        "</section>\n",
    ]
    if tables:
        parts.append('<section id="tables"><h2>Tables</h2>\n')
        parts.extend(_text_table(t) for t in tables)
        parts.append("</section>\n")
    parts.append('<section id="figures"><h2>Figures</h2>\n')
    for drawn in figures:
        spec = drawn.planned.spec
        key = spec.key
        parts.append(
            f'<figure id="{_esc(key)}">\n{figure_svg(drawn)}'
            f"<figcaption><strong>{_esc(spec.number)}: {_esc(spec.title)}.</strong> "
            f"{_esc(spec.caption)}</figcaption>\n</figure>\n"
        )
    parts.append("</section>\n")
    for extra in extra_sections:
        parts.append(
            f'<section id="{_esc(extra.key)}"><h2>{_esc(extra.title)}</h2>\n{extra.html}\n'
            "</section>\n"
        )
    if skipped:
        parts.append('<section id="skipped" class="skipped"><h2>Skipped</h2><ul>\n')
        parts.extend(
            f"<li><strong>{_esc(s.figure)}</strong>: {_esc(s.reason)}</li>\n" for s in skipped
        )
        parts.append("</ul></section>\n")
    folder = f"<dt>log folder</dt><dd><code>{_esc(prov.folder)}</code></dd>" if prov.folder else ""
    parts.append(
        '<section id="provenance"><h2>Provenance</h2>\n<dl>'
        f"<dt>report date</dt><dd>{_esc(prov.date_text)}</dd>"
        f"<dt>report made by</dt><dd>dynarm {_esc(prov.dynarm_version)}</dd>{folder}</dl>\n"
    )
    hash_tips = {(r, 3): h for r, h in enumerate(prov.hashes) if h}
    parts.append(_html_table(PROVENANCE_COLUMNS, prov.rows, wrap=(1, 8), cell_tips=hash_tips))
    parts.append("</section>\n</main>\n</body>\n</html>\n")
    path.write_text("".join(parts), encoding="utf-8")
