"""The sweep report: a self-contained HTML page (inline SVG) and a PDF with the same figures.

Figures, each drawn when the table has what it needs (otherwise the page says why not):

1. **Torque–thrust trade-off across W2** (the paper's Fig. 6 story as a curve): peak skeleton
   joint torque ``max_j max_t |τ_j|`` [N·m] and the largest thrust ``max_i max_t λ_i`` [N] against
   the thrust weight W2 (or W2/W1 when W1 varies), log x-axis, with the rated / peak torque and
   the thrust limit as reference lines. Needs at least two distinct uniform W2 values. One curve
   per combination of the other varied axes.
2. **Pareto front of peak joint torque vs peak thrust**: every successful point, the
   non-dominated ones (no other point has both less torque and less thrust) joined.
3. **Tracking error vs speed** (simulate sweeps over ``task.speed``): maximum and RMS
   end-effector position error [mm] against the task speed [m/s].

Simulations use the applied torque and thrust (``derived.*`` columns of the table). Matplotlib is
imported inside the functions and used without pyplot (no global state, no display needed).
"""

from __future__ import annotations

import html
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import TYPE_CHECKING, Any

from dynarm_cli.log.atomic import atomic_write
from dynarm_cli.sweep.spec import Sweep
from dynarm_cli.sweep.table import SweepTable

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "ReportFigure",
    "pareto_front",
    "report_figures",
    "write_report",
]

TAU = "derived.peak_skeleton_abs_tau"
THRUST = "derived.max_thrust"
SPEED = "task.speed"


@dataclass
class ReportFigure:
    """One figure of the report, or the reason it was not drawn.

    Attributes:
        key: ``tradeoff``, ``pareto`` or ``tracking``.
        title: heading.
        figure: the matplotlib figure, or ``None`` when skipped.
        note: caption, or the reason the figure was skipped.
    """

    key: str
    title: str
    figure: Figure | None
    note: str


def _num(value: Any) -> float | None:
    """A finite float or ``None``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    x = float(value)
    return x if math.isfinite(x) else None


def pareto_front(points: Sequence[tuple[float, float]]) -> list[int]:
    """Indices of the non-dominated points when minimising both coordinates, sorted by x.

    A point is dominated when another is no worse in both coordinates and better in one.
    """
    front: list[int] = []
    for i, (xi, yi) in enumerate(points):
        dominated = any(
            (xj <= xi and yj <= yi) and (xj < xi or yj < yi)
            for j, (xj, yj) in enumerate(points)
            if j != i
        )
        if not dominated:
            front.append(i)
    return sorted(front, key=lambda i: (points[i][0], points[i][1]))


def _groups(
    rows: Sequence[dict[str, Any]], varied: Sequence[str], exclude: set[str]
) -> list[tuple[str, list[dict[str, Any]]]]:
    """Rows grouped by the values of the varied keys not in ``exclude`` (label, rows)."""
    others = [k for k in varied if k not in exclude]
    groups: dict[str, list[dict[str, Any]]] = {}
    for row in rows:
        label = ", ".join(f"{k}={row.get(k)}" for k in others)
        groups.setdefault(label, []).append(row)
    return list(groups.items())


def _limit(
    rows: Sequence[dict[str, Any]], suffix: str, group: str | None, pick: Any
) -> float | None:
    """A limit over the joints / rotors columns ``<...>.<suffix>`` (``pick``: min or max)."""
    values: list[float] = []
    for row in rows[:1]:
        for key, value in row.items():
            if not key.endswith(suffix):
                continue
            if group is not None:
                prefix = key[: -len(suffix)]
                if row.get(prefix + ".group") != group:
                    continue
            x = _num(value)
            if x is not None:
                values.append(x)
    return pick(values) if values else None


def _tradeoff(table: SweepTable) -> ReportFigure:
    """Figure 1: peak torque and max thrust against W2."""
    from matplotlib.figure import Figure

    title = "Torque–thrust trade-off across W2"
    rows = [r for r in table.ok_rows() if _num(r.get("weights.w2")) and _num(r.get(TAU))]
    w2s = {r["weights.w2"] for r in rows}
    if len(w2s) < 2:
        return ReportFigure(
            "tradeoff",
            title,
            None,
            "not drawn: needs at least two successful points with distinct uniform thrust "
            "weights W2 (vary id.weights.thrust or id.case)",
        )
    ratio = any(_num(r.get("weights.w1")) not in (None, 1.0) for r in rows)
    xlabel = "W2 / W1" if ratio else "thrust weight W2 (W1 = 1)"

    def x_of(r: dict[str, Any]) -> float:
        w1 = _num(r.get("weights.w1")) or 1.0
        return float(r["weights.w2"]) / (w1 if ratio else 1.0)

    fig = Figure(figsize=(8.0, 4.2), layout="constrained")
    ax_tau, ax_lam = fig.subplots(1, 2, sharex=True)
    exclude = {"id.weights.thrust", "id.case", "id.weights.torque"}
    for label, group in _groups(rows, table.varied, exclude):
        group = sorted(group, key=x_of)
        xs = [x_of(r) for r in group]
        ax_tau.plot(xs, [r[TAU] for r in group], "o-", label=label or None)
        ax_lam.plot(xs, [_num(r.get(THRUST)) for r in group], "s-", label=label or None)
    rated = _limit(rows, ".limit.tau_rated", "skeleton", min)
    peak = _limit(rows, ".limit.tau_peak", "skeleton", min)
    lam_max = _limit(rows, ".limit.thrust_max", None, max)
    if rated is not None:
        ax_tau.axhline(rated, color="0.4", ls="--", lw=1, label=f"rated {rated:g} N·m")
    if peak is not None:
        ax_tau.axhline(peak, color="0.4", ls=":", lw=1, label=f"peak {peak:g} N·m")
    if lam_max is not None:
        ax_lam.axhline(lam_max, color="0.4", ls="--", lw=1, label=f"thrust max {lam_max:g} N")
    ax_tau.set(xscale="log", xlabel=xlabel, ylabel="peak skeleton |τ| [N·m]")
    ax_lam.set(xscale="log", xlabel=xlabel, ylabel="max thrust λ [N]")
    for ax in (ax_tau, ax_lam):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    failed = sum(r.get("point.status") == "failed" for r in table.rows)
    note = (
        "Larger W2 penalises thrust: the joints carry the motion (torque up, thrust down); "
        "smaller W2 shifts the load to the rotors until a rotor saturates."
    )
    if failed:
        note += f" {failed} failed point(s) are not drawn."
    return ReportFigure("tradeoff", title, fig, note)


def _pareto(table: SweepTable) -> ReportFigure:
    """Figure 2: Pareto front of peak joint torque vs peak thrust."""
    from matplotlib.figure import Figure

    title = "Pareto front: peak joint torque vs peak thrust"
    rows = [r for r in table.ok_rows() if _num(r.get(TAU)) is not None and _num(r.get(THRUST))]
    if not rows:
        return ReportFigure("pareto", title, None, "not drawn: no successful point")
    pts = [(float(r[THRUST]), float(r[TAU])) for r in rows]
    front = pareto_front(pts)
    fig = Figure(figsize=(6.0, 4.5), layout="constrained")
    ax = fig.subplots()
    ax.scatter([p[0] for p in pts], [p[1] for p in pts], s=18, color="0.6", label="points")
    ax.plot(
        [pts[i][0] for i in front],
        [pts[i][1] for i in front],
        "o-",
        color="C3",
        label=f"Pareto front ({len(front)} points)",
    )
    for i in front:
        w2 = _num(rows[i].get("weights.w2"))
        text = f"W2={w2:.3g}" if w2 is not None else f"#{rows[i]['point.index']}"
        ax.annotate(text, pts[i], fontsize=7, xytext=(4, 4), textcoords="offset points")
    ax.set(xlabel="max thrust λ [N]", ylabel="peak skeleton |τ| [N·m]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return ReportFigure(
        "pareto",
        title,
        fig,
        "Non-dominated points: no other point needs both less peak torque and less peak thrust.",
    )


def _tracking(table: SweepTable, mode: str) -> ReportFigure:
    """Figure 3: tracking error against task speed (simulate sweeps)."""
    from matplotlib.figure import Figure

    title = "Tracking error vs speed"
    if mode != "simulate" or SPEED not in table.varied:
        return ReportFigure(
            "tracking",
            title,
            None,
            "not drawn: needs a simulate sweep with a task.speed axis",
        )
    rows = [
        r
        for r in table.ok_rows()
        if _num(r.get(SPEED)) is not None and _num(r.get("tracking.ee_pos_error_max")) is not None
    ]
    if not rows:
        return ReportFigure("tracking", title, None, "not drawn: no successful point")
    fig = Figure(figsize=(6.0, 4.2), layout="constrained")
    ax = fig.subplots()
    for n, (label, group) in enumerate(_groups(rows, table.varied, {SPEED})):
        group = sorted(group, key=lambda r: float(r[SPEED]))
        xs = [float(r[SPEED]) for r in group]
        prefix = f"{label}: " if label else ""
        ax.plot(
            xs,
            [1e3 * float(r["tracking.ee_pos_error_max"]) for r in group],
            "o-",
            color=f"C{n}",
            label=f"{prefix}max",
        )
        rms = [_num(r.get("tracking.ee_pos_error_rms")) for r in group]
        ax.plot(
            xs,
            [1e3 * v if v is not None else math.nan for v in rms],
            "s--",
            color=f"C{n}",
            label=f"{prefix}RMS",
        )
    ax.set(xlabel="task speed [m/s]", ylabel="end-effector position error [mm]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    failed = [r for r in table.rows if r.get("point.status") == "failed"]
    note = "Closed-loop simulation (DART); error = ‖p − p_target‖ of the end effector."
    if failed:
        speeds = ", ".join(str(r.get(SPEED)) for r in failed)
        note += f" Failed (not drawn): speed {speeds}."
    return ReportFigure("tracking", title, fig, note)


def report_figures(table: SweepTable, mode: str) -> list[ReportFigure]:
    """The three report figures (or the reasons they were skipped), in order."""
    return [_tradeoff(table), _pareto(table), _tracking(table, mode)]


def _svg(fig: Figure) -> str:
    """The figure as an inline ``<svg>`` element (no XML prolog, no date)."""
    buf = io.StringIO()
    fig.savefig(buf, format="svg", metadata={"Date": None})
    text = buf.getvalue()
    start = text.find("<svg")
    return text[start:] if start >= 0 else text


_SUMMARY_COLUMNS: tuple[tuple[str, str], ...] = (
    ("weights.w2", "W2"),
    (TAU, "peak |τ| [N·m]"),
    ("derived.peak_skeleton_tau_ratio_rated", "|τ| / rated"),
    (THRUST, "max λ [N]"),
    ("totals.flagged_steps", "flagged"),
    ("tracking.ee_pos_error_max", "ee err max [m]"),
    ("point.wall_time", "wall [s]"),
)


def _fmt(value: Any) -> str:
    """Cell text."""
    if value is None:
        return "–"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def _html(sweep: Sweep, table: SweepTable, figures: Sequence[ReportFigure]) -> str:
    """The report page."""
    esc = html.escape
    ok = len(table.ok_rows())
    failed = sum(r.get("point.status") == "failed" for r in table.rows)
    missing = len(table.rows) - ok - failed
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>dynarm sweep {esc(sweep.name)}</title>",
        "<style>body{font-family:sans-serif;max-width:70em;margin:1em auto;padding:0 1em}"
        "table{border-collapse:collapse;font-size:0.8em}td,th{border:1px solid #ccc;"
        "padding:2px 6px;text-align:right}th{background:#eee}td.l{text-align:left}"
        ".failed{background:#fdd}.note{color:#444;font-size:0.9em}svg{max-width:100%;"
        "height:auto}</style></head><body>",
        f"<h1>Sweep {esc(sweep.name)}</h1>",
        f"<p>mode <b>{esc(sweep.mode)}</b>, base scenario <code>{esc(str(sweep.base_path))}"
        f"</code>, axes {esc(', '.join(table.varied))}; {len(table.rows)} points: {ok} ok, "
        f"{failed} failed" + (f", {missing} not run" if missing else "") + ". Generated "
        f"{datetime.now(timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}.</p>",
    ]
    for n, fig in enumerate(figures, start=1):
        parts.append(f"<h2>{n}. {esc(fig.title)}</h2>")
        if fig.figure is not None:
            parts.append(_svg(fig.figure))
        parts.append(f'<p class="note">{esc(fig.note)}</p>')
    columns = [("point.index", "#"), ("point.id", "id"), ("point.status", "status")]
    columns += [(k, k) for k in table.varied if k != "weights.w2"]
    columns += [c for c in _SUMMARY_COLUMNS if c[0] in table.columns]
    parts.append("<h2>Points</h2><table><tr>")
    parts += [f"<th>{esc(h)}</th>" for _, h in columns] + ["<th>error</th></tr>"]
    for row in table.rows:
        cls = ' class="failed"' if row.get("point.status") == "failed" else ""
        parts.append(f"<tr{cls}>")
        parts += [f"<td>{esc(_fmt(row.get(k)))}</td>" for k, _ in columns]
        error = row.get("point.error")
        kind = row.get("point.error_type")
        text = f"{kind}: {error}" if error else ""
        parts.append(f'<td class="l">{esc(text)}</td></tr>')
    parts.append("</table>")
    parts.append(
        '<p class="note">Full metrics: table.csv / table.parquet next to this page; per point: '
        "points/&lt;id&gt;/summary.json and the MCAP log.</p></body></html>"
    )
    return "\n".join(parts) + "\n"


def write_report(
    sweep: Sweep,
    table: SweepTable,
    out_dir: Path,
    *,
    html_name: str = "report.html",
    pdf_name: str = "report.pdf",
) -> tuple[Path, Path]:
    """Write the HTML report and the PDF (title page + one page per drawn figure), atomically.

    Returns:
        ``(html_path, pdf_path)``.
    """
    from matplotlib.backends.backend_pdf import PdfPages
    from matplotlib.figure import Figure

    figures = report_figures(table, sweep.mode)
    html_path = Path(out_dir) / html_name
    pdf_path = Path(out_dir) / pdf_name
    with atomic_write(html_path) as tmp:
        tmp.write_text(_html(sweep, table, figures), encoding="utf-8")
    with atomic_write(pdf_path) as tmp, PdfPages(tmp, metadata={"CreationDate": None}) as pdf:
        title = Figure(figsize=(8.27, 5.0))
        ok = len(table.ok_rows())
        failed = sum(r.get("point.status") == "failed" for r in table.rows)
        lines = [
            f"dynarm sweep {sweep.name}",
            "",
            f"mode: {sweep.mode}",
            f"base: {sweep.base_path.name}",
            f"axes: {', '.join(table.varied)}",
            f"points: {len(table.rows)} ({ok} ok, {failed} failed)",
            "",
        ]
        lines += [f"{n}. {f.title}: {f.note}" for n, f in enumerate(figures, start=1)]
        title.text(0.05, 0.95, "\n".join(lines), va="top", fontsize=9, wrap=True)
        pdf.savefig(title)
        for fig in figures:
            if fig.figure is not None:
                pdf.savefig(fig.figure)
    return html_path, pdf_path
