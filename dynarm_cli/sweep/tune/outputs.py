"""The outputs of ``dynarm tune``: JSON, the search history (CSV), figure, tuned scenario."""

from __future__ import annotations

import csv
import json
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

from dynarm_cli.log.atomic import atomic_write
from dynarm_cli.scenario import Scenario, scenario_to_yaml
from dynarm_cli.sweep.tune.model import OBJECTIVES, TuneEvaluation, TuneResult
from dynarm_cli.sweep.tune.search import tuned_scenario

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def tune_figure(result: TuneResult) -> Figure:
    """Objective of every evaluation (feasible dots, infeasible crosses) and the best so far."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 3.6), layout="constrained")
    ax = fig.subplots()
    best: list[tuple[int, float]] = []
    running: float | None = None
    for e in result.evaluations:
        if e.feasible and e.objective is not None:
            running = e.objective if running is None else min(running, e.objective)
        if running is not None:
            best.append((e.index, running))
    ok = [
        (e.index, e.objective) for e in result.evaluations if e.feasible and e.objective is not None
    ]
    bad = [
        (e.index, e.objective)
        for e in result.evaluations
        if not e.feasible and e.objective is not None
    ]
    ax.plot([i for i, _ in ok], [v for _, v in ok], "o", ms=3, color="C0", label="run")
    ax.plot([i for i, _ in bad], [v for _, v in bad], "x", ms=4, color="C3", label="infeasible")
    if best:
        ax.step([i for i, _ in best], [v for _, v in best], where="post", color="C2", zorder=3,
                label="best so far")  # fmt: skip
    for case, e in result.table_iii().items():
        if e.objective is not None:
            ax.annotate(case, (e.index, e.objective), fontsize=7, xytext=(3, 3),
                        textcoords="offset points")  # fmt: skip
    terms = ", ".join(f"{w:g}·{k}" for k, w in result.settings.objective.items())
    ax.set(xlabel="evaluation", ylabel=f"objective ({terms})")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    fig.suptitle(f"dynarm tune {result.scenario_name} ({result.settings.method})")
    return fig


def history_rows(result: TuneResult) -> list[dict[str, Any]]:
    """One flat row per evaluation: index, stage, status, objective, terms, weights, why."""
    rows = []
    for e in result.evaluations:
        row: dict[str, Any] = {
            "index": e.index,
            "stage": e.stage,
            "feasible": e.feasible,
            "objective": e.objective,
            **{name: e.terms.get(name) for name in OBJECTIVES},
            "mean_power": e.mean_power,
            "peak_abs_tau": e.peak_abs_tau,
            "max_thrust": e.max_thrust,
            **{f"W1.{n}": w for n, w in e.torque.items()},
            **{f"W2.{n}": w for n, w in e.thrust.items()},
            "violations": "; ".join(e.violations),
            "error": e.error or "",
        }
        rows.append(row)
    return rows


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def write_tune_outputs(result: TuneResult, s: Scenario, out_dir: Path) -> dict[str, Path]:
    """Write ``tune.json`` (request, power constants, best, Table III), ``tune_history.csv`` and
    ``tune_history.json`` (every evaluation), ``tune.svg`` / ``tune.pdf`` and, when a feasible
    weight set was found, ``tuned.yaml``, each atomically.

    Returns:
        File role (``json``, ``csv``, ``history``, ``svg``, ``pdf``, ``scenario``) -> path.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {
        "json": out_dir / "tune.json",
        "csv": out_dir / "tune_history.csv",
        "history": out_dir / "tune_history.json",
        "svg": out_dir / "tune.svg",
        "pdf": out_dir / "tune.pdf",
    }
    for key, payload in (
        ("json", result.to_dict()),
        ("history", [asdict(e) for e in result.evaluations]),
    ):
        with atomic_write(paths[key]) as tmp:
            text = json.dumps(payload, indent=2, allow_nan=False, ensure_ascii=False)
            tmp.write_text(text + "\n", encoding="utf-8")
    rows = history_rows(result)
    with atomic_write(paths["csv"]) as tmp, open(tmp, "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        if rows:
            writer.writerow(rows[0])
            for row in rows:
                writer.writerow([_cell(v) for v in row.values()])
    fig = tune_figure(result)
    for kind in ("svg", "pdf"):
        with atomic_write(paths[kind]) as tmp:
            fig.savefig(tmp, format=kind, metadata={"Date": None} if kind == "svg" else None)
    if result.best is not None:
        paths["scenario"] = out_dir / "tuned.yaml"
        tuned = tuned_scenario(s, result)
        header = (
            f"# dynarm tune ({result.settings.method}, {result.settings.mode}): objective "
            f"{result.value:.6g} after {len(result.evaluations)} runs\n"
        )
        with atomic_write(paths["scenario"]) as tmp:
            tmp.write_text(header + scenario_to_yaml(tuned), encoding="utf-8")
    return paths


def _num(value: float | None, fmt: str = ".4g") -> str:
    return "–" if value is None else format(value, fmt)


def comparison_rows(result: TuneResult) -> list[list[str]]:
    """Tuned weights against Table III's cases and the start, evaluated the same way (text rows,
    header first)."""
    rows = [
        [
            "weights",
            "feasible",
            "objective",
            "energy [J]",
            "peak |τ|/rated",
            "thrust margin",
            "max λ [N]",
            "why",
        ]
    ]

    def row(label: str, e: TuneEvaluation) -> list[str]:
        return [
            label,
            "yes" if e.feasible else "no",
            _num(e.objective),
            _num(e.terms.get("energy"), ".1f"),
            _num(e.terms.get("peak_torque"), ".3f"),
            _num(e.terms.get("thrust_margin"), ".3f"),
            _num(e.max_thrust, ".2f"),
            "; ".join(e.violations),
        ]

    for case, e in result.table_iii().items():
        rows.append(row(f"case {case}", e))
    rows += [row("start", e) for e in result.evaluations if e.stage == "start"]
    if result.best is not None:
        rows.append(row("tuned", result.best))
    return rows
