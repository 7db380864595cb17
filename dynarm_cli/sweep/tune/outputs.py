"""The outputs of ``dynarm tune``: JSON, the searched curve (CSV, text), figure, tuned scenario."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from dynarm_cli.log.atomic import atomic_write
from dynarm_cli.scenario import Scenario, scenario_to_yaml
from dynarm_cli.sweep.tune.model import TuneResult
from dynarm_cli.sweep.tune.search import tuned_scenario

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def tune_figure(result: TuneResult) -> Figure:
    """Objective, peak torque and max thrust against W2 (log x); chosen point starred."""
    from matplotlib.figure import Figure

    curve = result.curve()
    fig = Figure(figsize=(9.0, 3.8), layout="constrained")
    ax_obj, ax_tau, ax_lam = fig.subplots(1, 3, sharex=True)
    for ax, attr, label in (
        (ax_obj, "objective", f"{result.objective}"),
        (ax_tau, "peak_skeleton_abs_tau", "peak skeleton |τ| [N·m]"),
        (ax_lam, "max_thrust", "max thrust λ [N]"),
    ):
        xs = [e.w2 for e in curve if getattr(e, attr) is not None]
        ys = [getattr(e, attr) for e in curve if getattr(e, attr) is not None]
        ax.plot(xs, ys, "-", color="0.6", lw=1)
        ok = [e for e in curve if e.feasible and getattr(e, attr) is not None]
        bad = [e for e in curve if not e.feasible and getattr(e, attr) is not None]
        ax.plot([e.w2 for e in ok], [getattr(e, attr) for e in ok], "o", color="C0", ms=4)
        ax.plot(
            [e.w2 for e in bad],
            [getattr(e, attr) for e in bad],
            "x",
            color="C3",
            ms=5,
            label="infeasible",
        )
        if result.best is not None and getattr(result.best, attr) is not None:
            ax.plot(
                [result.best.w2],
                [getattr(result.best, attr)],
                "*",
                color="C2",
                ms=12,
                label=f"chosen W2 = {result.best.w2:.3g}",
            )
        ax.set(xscale="log", xlabel="thrust weight W2", ylabel=label)
        ax.grid(True, which="both", alpha=0.3)
    ax_obj.legend(fontsize=7)
    fig.suptitle(f"dynarm tune {result.scenario_name}: {result.objective} ({result.mode})")
    return fig


_CURVE_FIELDS: tuple[str, ...] = (
    "w2",
    "stage",
    "feasible",
    "objective",
    "peak_torque_ratio",
    "peak_skeleton_abs_tau",
    "max_thrust",
    "peak_thrust_ratio",
    "mean_power",
    "energy",
    "tracking_error",
    "violations",
    "error",
)


def _csv_cell(value: Any) -> str:
    """CSV text of a curve value."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (tuple, list)):
        return "; ".join(str(v) for v in value)
    return str(value)


def write_tune_outputs(result: TuneResult, s: Scenario, out_dir: Path) -> dict[str, Path]:
    """Write ``tune.json``, ``tune_curve.csv``, ``tune.svg``, ``tune.pdf`` and, when a feasible
    weight was found, ``tuned.yaml`` (the scenario with ``id.weights`` set), each atomically.

    Returns:
        File role (``json``, ``csv``, ``svg``, ``pdf``, ``scenario``) -> path.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {
        "json": out_dir / "tune.json",
        "csv": out_dir / "tune_curve.csv",
        "svg": out_dir / "tune.svg",
        "pdf": out_dir / "tune.pdf",
    }
    with atomic_write(paths["json"]) as tmp:
        text = json.dumps(result.to_dict(), indent=2, allow_nan=False, ensure_ascii=False)
        tmp.write_text(text + "\n", encoding="utf-8")
    with atomic_write(paths["csv"]) as tmp, open(tmp, "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(_CURVE_FIELDS)
        for e in result.curve():
            writer.writerow([_csv_cell(getattr(e, name)) for name in _CURVE_FIELDS])
    fig = tune_figure(result)
    for kind in ("svg", "pdf"):
        with atomic_write(paths[kind]) as tmp:
            fig.savefig(tmp, format=kind, metadata={"Date": None} if kind == "svg" else None)
    if result.w2 is not None:
        paths["scenario"] = out_dir / "tuned.yaml"
        tuned = tuned_scenario(s, result)
        header = (
            f"# dynarm tune: {result.objective} ({result.mode}) chose W2 = {result.w2:.6g} "
            f"(W1 = {result.w1}); objective {result.value:.6g}\n"
        )
        with atomic_write(paths["scenario"]) as tmp:
            tmp.write_text(header + scenario_to_yaml(tuned), encoding="utf-8")
    return paths


def curve_table(result: TuneResult) -> list[list[str]]:
    """The searched curve as text rows (header first), for the CLI to print."""
    rows = [["W2", "stage", "feasible", result.objective, "peak |τ| [N·m]", "max λ [N]", "why"]]
    for e in result.curve():
        rows.append(
            [
                f"{e.w2:.4g}",
                e.stage,
                "yes" if e.feasible else "no",
                "–" if e.objective is None else f"{e.objective:.4g}",
                "–" if e.peak_skeleton_abs_tau is None else f"{e.peak_skeleton_abs_tau:.2f}",
                "–" if e.max_thrust is None else f"{e.max_thrust:.2f}",
                "; ".join(e.violations) if e.violations else "",
            ]
        )
    return rows
