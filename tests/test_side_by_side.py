"""dynarm run's parallel parts: the suite's runs on the pool, the HTML beside the PDF."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dynarm_cli.log.atomic import atomic_write, recorded_outputs
from dynarm_cli.pipeline.suite import PlannedRun, run_suite
from dynarm_cli.report import side_by_side
from dynarm_cli.report.errors import ReportError
from dynarm_cli.report.side_by_side import write_side_by_side
from dynarm_cli.scenario import load_scenario
from dynarm_cli.sweep.suite_pool import run_suite_parallel
from tests.conftest import ROOT


def _write(path: Path, text: str) -> None:
    with atomic_write(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def test_forked_render_is_committed_after_here(tmp_path: Path) -> None:
    a, b = tmp_path / "a.html", tmp_path / "b.pdf"
    with recorded_outputs() as written:
        write_side_by_side(lambda p: p.write_text("A"), a, lambda: _write(b, "B"))
    assert a.read_text() == "A" and b.read_text() == "B"
    assert [c.path for c in written] == [b, a]  # the forked file after this one, as serially
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.html", "b.pdf"]


def test_a_failing_forked_render_raises_here(tmp_path: Path) -> None:
    calls = []

    def broken(_path: Path) -> None:
        calls.append(1)
        raise ReportError("no space for the SVG")

    with pytest.raises(ReportError, match="no space for the SVG"):
        write_side_by_side(broken, tmp_path / "a.html", lambda: _write(tmp_path / "b", "B"))
    assert calls == [1]  # the forked attempt ran in the child; this one here
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b"]


def test_an_interrupt_here_leaves_no_forked_file(tmp_path: Path) -> None:
    import time

    def slow(path: Path) -> None:
        path.write_text("partial")
        time.sleep(30)

    def interrupted() -> None:
        time.sleep(0.3)
        raise KeyboardInterrupt

    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        write_side_by_side(slow, tmp_path / "a.html", interrupted)
    assert time.monotonic() - t0 < 5
    assert list(tmp_path.iterdir()) == []  # neither the file nor its temporary


def test_a_finished_forked_render_is_not_committed_when_here_fails(tmp_path: Path) -> None:
    def fails() -> None:
        import time

        time.sleep(0.5)  # the forked render is done by then
        raise ReportError("PDF failed")

    with pytest.raises(ReportError, match="PDF failed"):
        write_side_by_side(lambda p: p.write_text("A"), tmp_path / "a.html", fails)
    assert list(tmp_path.iterdir()) == []


def test_one_core_runs_both_here(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(side_by_side, "_cores", lambda: 1)
    order: list[str] = []

    def render(path: Path) -> None:
        order.append("forked")
        path.write_text("A")

    write_side_by_side(render, tmp_path / "a", lambda: order.append("here"))
    assert order == ["here", "forked"] and (tmp_path / "a").read_text() == "A"


def test_parallel_suite_gives_the_serial_results(tmp_path: Path) -> None:
    s = load_scenario(ROOT / "scenarios" / "fig5_case_C.yaml")
    runs = [
        PlannedRun(s, "plan", "plan"),
        PlannedRun(s, "simulate", "sim"),
        PlannedRun(s, "plan", "plan2"),
    ]
    with recorded_outputs() as written:
        fast = run_suite_parallel(runs, tmp_path / "p", workers=2)
    serial = run_suite(runs, tmp_path / "s")
    assert [f.log.parent.name for f in fast] == ["plan", "sim", "plan2"]
    for a, b in zip(fast, serial, strict=True):
        assert a.dataset is not None and b.dataset is not None
        keep = [i for i, c in enumerate(a.dataset.columns()) if "solve_time" not in c]
        assert a.dataset.columns() == b.dataset.columns() and len(keep) > 100
        np.testing.assert_array_equal(a.dataset.matrix()[:, keep], b.dataset.matrix()[:, keep])
        assert a.summary.tracking == b.summary.tracking
    recorded = {c.path for c in written}
    assert {f.log for f in fast} <= recorded and {f.summary_path for f in fast} <= recorded
