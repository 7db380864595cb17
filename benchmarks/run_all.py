"""Every benchmark in one command, in sequence; prints each script's own figures, then the table
of issue 14's targets (before → after) from the ``RESULT`` lines the scripts print.

Run: ``python benchmarks/run_all.py`` (about 6 minutes on a 2-core machine). The figures in
docs/performance.md come from these scripts; run them one at a time for more repeats. Ratios in
the table (closed loop / DART alone, dynarm / authors' ID step, 2 / 1 sweep workers) are measured
side by side within one script, so they hold when the machine's load changes; absolute times
(the paper suite, ``--help``) do not.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
DOCS = HERE.parent / "docs"
SCRIPTS = (
    ("bench_id.py", "--repeat", "3"),
    ("bench_flight.py", "--repeat", "3"),
    ("bench_flight_loop.py", "--repeat", "3"),
    ("bench_plan.py", "--repeat", "3"),
    ("bench_sim.py", "--repeat", "5"),
    ("bench_report.py", "--repeat", "2"),
    ("bench_sweep.py", "--repeat", "3"),
    ("bench_suite.py", "--repeat", "3"),
    ("bench_scaling.py", "--repeat", "3", "--plot", str(DOCS / "scaling.png")),
)

#: (label, RESULT key, before (issue 14 / docs/performance.md), target, higher is better)
TARGETS = (
    ("closed loop / DART alone, Fig. 5 task", "sim_ratio_fig5_case_C", 0.23, 0.33, True),
    ("closed loop / DART alone, Fig. 8 task", "sim_ratio_fig8_figure_eight", 0.19, 0.33, True),
    (
        "  the same with the plan ahead timed, Fig. 5",
        "sim_ratio_plan_fig5_case_C",
        0.23,
        0.33,
        True,
    ),
    (
        "  the same with the plan ahead timed, Fig. 8",
        "sim_ratio_plan_fig8_figure_eight",
        0.19,
        0.33,
        True,
    ),
    ("sweep at 1 kHz, 2 workers / 1 (medians)", "sweep_scaling_1000hz", 1.39, 1.8, True),
    (
        "sweep at 1 kHz, 2 / 1, median of side-by-side pairs",
        "sweep_pair_median_1000hz",
        1.39,
        1.8,
        True,
    ),
    ("paper suite `dynarm run`, warm [s]", "suite_s", 16.5, 10.0, False),
    ("ID step, authors / dynarm, dynarm3", "id_ratio_dynarm3", 5.5, 5.0, True),
    ("ID step, authors / dynarm, dynarm4x2", "id_ratio_dynarm4x2", 5.9, 5.0, True),
    ("`dynarm --help` [ms]", "help_ms", 200.0, 500.0, False),
)


def _run(script: str, args: list[str], results: dict[str, float]) -> int:
    proc = subprocess.Popen(
        [sys.executable, str(HERE / script), *args], stdout=subprocess.PIPE, text=True
    )
    assert proc.stdout is not None
    for line in proc.stdout:
        if line.startswith("RESULT "):
            key, _, value = line[7:].strip().partition("=")
            results[key] = float(value)
        else:
            sys.stdout.write(line)
            sys.stdout.flush()
    return proc.wait()


def _table(results: dict[str, float]) -> None:
    print("\n=== targets of issue 14 (before: the issue / docs; after: this run)")
    print(f"{'figure':56s} {'before':>8s} {'after':>8s} {'target':>8s}  met")
    for label, key, before, target, higher in TARGETS:
        after = results.get(key)
        if after is None:
            print(f"{label:56s} {before:8.3g} {'—':>8s} {target:8.3g}  (not measured)")
            continue
        met = after >= target if higher else after <= target
        sign = "≥" if higher else "≤"
        print(
            f"{label:56s} {before:8.3g} {after:8.3g} {sign}{target:7.3g}  {'yes' if met else 'NO'}"
        )
    extra = [
        ("closed-loop RTF, Fig. 5 / Fig. 8", ("sim_rtf_fig5_case_C", "sim_rtf_fig8_figure_eight")),
        ("DART-alone RTF, Fig. 5 / Fig. 8", ("dart_rtf_fig5_case_C", "dart_rtf_fig8_figure_eight")),
        ("ID step [µs], dynarm3 / dynarm4x2", ("id_us_dynarm3", "id_us_dynarm4x2")),
        ("paper suite CPU [s] (all processes)", ("suite_cpu_s",)),
        (
            "flight ID step with its terms [µs, prototype scale], cone / polyhedral "
            "(issue 15: ≤ 100 / ≤ 40)",
            ("flight_cone_terms_norm_us", "flight_polyhedral_terms_norm_us"),
        ),
        (
            "flight ID solve alone [µs, prototype scale], cone / polyhedral",
            ("flight_cone_norm_us", "flight_polyhedral_norm_us"),
        ),
        (
            "flight ID step with its terms / fixed-base step, cone / polyhedral",
            ("flight_cone_terms_ratio", "flight_polyhedral_terms_ratio"),
        ),
        (
            "flight closed-loop RTF with the log, hover clarabel / daqp (issue 15: ≥ 5)",
            ("flight_loop_rtf_hover_clarabel", "flight_loop_rtf_hover_daqp"),
        ),
        (
            "flight closed-loop RTF with the log, swing clarabel / daqp (issue 15: ≥ 5)",
            ("flight_loop_rtf_swing_clarabel", "flight_loop_rtf_swing_daqp"),
        ),
        (
            "flight closed-loop RTF with the log and the plan ahead, hover / swing, clarabel",
            ("flight_loop_rtf_plan_hover_clarabel", "flight_loop_rtf_plan_swing_clarabel"),
        ),
        (
            "flight closed-loop RTF with the log, swing, backend every step, clarabel / daqp",
            (
                "flight_loop_rtf_swing_clarabel_no_shortcut",
                "flight_loop_rtf_swing_daqp_no_shortcut",
            ),
        ),
        (
            "  DART alone (flyer) / fixed-base closed loop (Fig. 5), same run",
            ("flight_dart_rtf", "flight_fixed_loop_rtf"),
        ),
    ]
    for label, keys in extra:
        values = " / ".join(f"{results[k]:.3g}" if k in results else "—" for k in keys)
        print(f"  {label}: {values}")


def main() -> int:
    results: dict[str, float] = {}
    for script, *args in SCRIPTS:
        load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
        print(f"\n=== {script} {' '.join(args)}  ({time.strftime('%H:%M:%S')}, load {load:.2f})")
        sys.stdout.flush()
        code = _run(script, list(args), results)
        if code != 0:
            print(f"{script} failed with exit code {code}", file=sys.stderr)
            return code
    _table(results)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
