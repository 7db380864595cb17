"""log/chunk_store.py and ``log.compression``: the flight log's open chunk in numpy writes the
``mcap`` library's bytes, and every compression reads back through every reader."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer as McapWriter

from dynarm_cli.log import McapLogWriter, chunk_store, mcap_fast, read_log
from dynarm_cli.log import mcap_writer as writer_module
from dynarm_cli.log.chunk_kernels import group_messages
from dynarm_cli.log.chunk_store import ChunkedWriter, ChunkStore
from dynarm_cli.log.flight_channels import (
    FLIGHT_ZSTD_LEVEL,
    FlightLogWriter,
    FlightStepRecord,
    read_flight_series,
)
from dynarm_cli.log.flight_read import read_flight_arrays
from dynarm_cli.log.records import LogMeta
from dynarm_cli.log.verify import verify_log
from tests.test_log import assert_log_equals, make_meta, make_records

FLIGHT_FIELDS = ("base_pose", "base_pose_target", "base_twist", "base_twist_target")


def flight_records(meta: LogMeta, n: int, seed: int) -> list[FlightStepRecord]:
    """``n`` seeded flight steps (statuses and limits vary: the dynamic channel)."""
    rng = np.random.default_rng(seed)
    out = []
    for rec in make_records(meta, n, seed, sim=True):
        base = {f.name: getattr(rec, f.name) for f in dataclasses.fields(rec)}
        out.append(
            FlightStepRecord(
                **base,
                base_pose=rng.normal(size=7),
                base_pose_target=rng.normal(size=7),
                base_twist=rng.normal(size=6),
                base_twist_target=rng.normal(size=6),
                thrust_vec=rng.normal(size=(meta.nr, 3)),
                base_pose_meas=rng.normal(size=7),
                base_twist_meas=rng.normal(size=6),
            )
        )
    return out


def write_flight(path: Path, meta: LogMeta, recs: list[Any], **kw: Any) -> FlightLogWriter:
    with FlightLogWriter(path, meta, sim=True, **kw) as log:
        for rec in recs:
            log.write_step(rec)
    return log


@pytest.fixture
def library_writer(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every log through ``mcap.writer.Writer.add_message`` and the library's chunk finish."""

    def plain(stream: Any, *, compression: str, level: int | None, **kw: Any) -> Any:
        assert level in (None, 3)
        return McapWriter(stream, compression=chunk_store._TYPES[compression], **kw)

    monkeypatch.setattr(writer_module, "open_writer", plain)
    monkeypatch.setattr(mcap_fast.ChunkAppender, "supports", staticmethod(lambda w: False))


@pytest.fixture(scope="module")
def flight() -> tuple[LogMeta, list[FlightStepRecord]]:
    meta = make_meta(6, 4, kind="sim")
    return meta, flight_records(meta, 60, seed=7)


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
@pytest.mark.parametrize("chunk_size", [1024 * 1024, 20_000, 3000, 1])
def test_flight_store_writes_the_librarys_bytes(
    flight: tuple[LogMeta, list[FlightStepRecord]],
    tmp_path: Path,
    request: pytest.FixtureRequest,
    compression: str,
    chunk_size: int,
) -> None:
    """Byte for byte ``Writer.add_message``'s file, steps crossing chunks included."""
    meta, recs = flight
    kw: dict[str, Any] = {"compression": compression, "chunk_size": chunk_size}
    if compression == "zstd":
        kw["compression_level"] = 3  # the library's level
    fast = write_flight(tmp_path / "fast.mcap", meta, recs, **kw)
    assert fast._store is not None and fast._template is not None
    request.getfixturevalue("library_writer")
    slow = write_flight(tmp_path / "slow.mcap", meta, recs, **kw)
    assert slow._store is None and slow._appender is None  # really the library's path
    assert (tmp_path / "fast.mcap").read_bytes() == (tmp_path / "slow.mcap").read_bytes()


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_fixed_base_log_keeps_the_librarys_bytes(
    tmp_path: Path, request: pytest.FixtureRequest, compression: str
) -> None:
    """A fixed-base log (the library's chunk builder, compressed by ChunkedWriter) is unchanged."""
    meta = make_meta(4, 2, kind="sim")
    records = make_records(meta, 50, seed=3, sim=True)
    paths = []
    for name in ("ours", "library"):
        if name == "library":
            request.getfixturevalue("library_writer")
        path = tmp_path / f"{name}.mcap"
        with McapLogWriter(path, meta, compression=compression, chunk_size=4000) as log:
            for rec in records:
                log.write_step(rec)
        paths.append(path)
    assert paths[0].read_bytes() == paths[1].read_bytes()


@pytest.mark.parametrize(
    ("compression", "level"),
    [("zstd", None), ("zstd", 1), ("zstd", -1), ("zstd", -7), ("zstd", 19), ("lz4", None),
     ("none", None)],
)  # fmt: skip
def test_every_compression_reads_back_through_every_reader(
    flight: tuple[LogMeta, list[FlightStepRecord]],
    tmp_path: Path,
    compression: str,
    level: int | None,
) -> None:
    meta, recs = flight
    path = tmp_path / "sim.mcap"
    write_flight(path, meta, recs, compression=compression, compression_level=level)
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        names = {ci.compression for ci in summary.chunk_indexes}
        assert names == {"" if compression == "none" else compression}
        count = sum(1 for _ in reader.iter_messages())  # the mcap library's own reader
    assert count == len(recs) * len(summary.channels)
    log = read_log(path)  # mcap_fast's chunk reader
    assert_log_equals(log, meta, recs)
    assert verify_log(path).ok  # chunk CRCs, counts, data-section and summary CRCs
    for series in (
        read_flight_arrays(path, meta.rotor_names),
        read_flight_series(path, meta.rotor_names),
    ):
        for name in FLIGHT_FIELDS:
            np.testing.assert_array_equal(series[name], np.array([getattr(r, name) for r in recs]))
        np.testing.assert_array_equal(series["thrust_vec"], np.array([r.thrust_vec for r in recs]))


def test_flight_log_default_is_zstd_at_the_flight_level(
    flight: tuple[LogMeta, list[FlightStepRecord]], tmp_path: Path
) -> None:
    meta, recs = flight
    write_flight(tmp_path / "a.mcap", meta, recs)
    write_flight(tmp_path / "b.mcap", meta, recs, compression_level=FLIGHT_ZSTD_LEVEL)
    write_flight(tmp_path / "c.mcap", meta, recs, compression_level=3)
    a, b, c = ((tmp_path / f"{n}.mcap").read_bytes() for n in "abc")
    assert a == b and a != c


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"compression": "gzip"}, r"compression 'gzip': must be one of zstd, lz4, none"),
        ({"compression": "lz4", "compression_level": 1}, r"only zstd takes a level, not lz4"),
        ({"compression_level": 23}, r"zstd takes an integer -7\.\.22"),
        ({"compression_level": 1.5}, r"zstd takes an integer -7\.\.22"),
    ],
)
def test_writer_refuses_an_unknown_compression(
    tmp_path: Path, kw: dict[str, Any], message: str
) -> None:
    with pytest.raises(ValueError, match=message):
        McapLogWriter(tmp_path / "x.mcap", make_meta(3, 2), **kw)
    assert not list(tmp_path.iterdir())  # nothing left behind


def test_group_messages_matches_the_librarys_indices() -> None:
    rows = np.array([[5, 10, 0, 40], [2, 10, 40, 80], [5, 11, 80, 120], [9, 11, 120, 130],
                     [2, 12, 130, 170]], dtype=np.int64)  # fmt: skip
    order, counts, entries = group_messages(rows)
    assert order.tolist() == [5, 2, 9] and counts.tolist() == [2, 2, 1]
    assert entries.tolist() == [[10, 0], [11, 80], [10, 40], [12, 130], [11, 120]]


def test_store_refuses_a_library_writer(tmp_path: Path) -> None:
    with open(tmp_path / "x.mcap", "wb") as f:
        assert not ChunkStore.supports(McapWriter(f))
        assert ChunkStore.supports(ChunkedWriter(f, compression="zstd", level=None))
        assert not ChunkStore.supports(
            ChunkedWriter(f, compression="zstd", level=None, use_chunking=False)
        )


# -- through the commands: a short flight simulated with each log.compression ----------------

COMPRESSION_KEYS = {
    "zstd": "log:\n  compression: zstd\n  compression_level: 3\n",
    "lz4": "log:\n  compression: lz4\n",
    "none": "log:\n  compression: none\n",
}


@pytest.fixture(scope="module")
def flight_runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """``sim.mcap`` of a 0.2 s hover, one per compression."""
    from dynarm_cli.cli.main import main
    from tests.conftest import ROOT

    text = (ROOT / "scenarios" / "flight_hover.yaml").read_text(encoding="utf-8")
    assert "hold_after: 9.9" in text
    text = text.replace("hold_after: 9.9", "hold_after: 0.1")
    out: dict[str, Path] = {}
    for name, keys in COMPRESSION_KEYS.items():
        folder = tmp_path_factory.mktemp(name)
        scenario = folder / "hover.yaml"
        scenario.write_text(text + keys, encoding="utf-8")
        assert main(["simulate", str(scenario), "-o", str(folder / "sim")]) == 0
        out[name] = folder / "sim" / "sim.mcap"
    return out


def test_every_command_reads_every_compression(
    flight_runs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from dynarm_cli.cli.main import main

    csv: dict[str, str] = {}
    for name, log in flight_runs.items():
        with open(log, "rb") as f:
            summary = make_reader(f).get_summary()
        assert summary is not None
        assert {ci.compression for ci in summary.chunk_indexes} == {"" if name == "none" else name}
        assert main(["info", str(log), "--verify"]) == 0
        out = tmp_path / name
        assert main(["export", str(log), "-o", str(out / "s.csv")]) == 0
        csv[name] = (out / "s.csv").read_text(encoding="utf-8")
        assert main(["export", str(log), "--format", "rosbag2", "-o", str(out / "bag")]) == 0
        assert main(["analyze", str(log), "-o", str(out / "analysis"), "--no-report"]) == 0
        assert main(["report", str(log), "-o", str(out / "report"), "--format", "html"]) == 0
        assert (out / "report" / "report.html").exists()
    capsys.readouterr()
    assert csv["lz4"] == csv["zstd"] == csv["none"]  # the same run, the same values
    logs = {name: read_log(path) for name, path in flight_runs.items()}
    for name in ("lz4", "none"):
        for field in ("t", "q", "tau", "thrust"):
            np.testing.assert_array_equal(getattr(logs[name], field), getattr(logs["zstd"], field))


def test_truncated_log_of_every_compression_is_refused_in_one_line(
    flight_runs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A log cut short (no summary, no end magic) is refused and `info --verify` says why,
    whatever its compression; one with a flipped chunk byte fails its checks."""
    from dynarm_cli.cli.main import main
    from dynarm_cli.errors import LogFormatError

    for name, log in flight_runs.items():
        data = log.read_bytes()
        cut = tmp_path / f"{name}_cut.mcap"
        cut.write_bytes(data[: len(data) // 2])
        with pytest.raises(LogFormatError):
            read_log(cut)
        assert main(["info", str(cut), "--verify"]) != 0
        assert "is truncated or was not closed" in capsys.readouterr().out
        with open(log, "rb") as f:
            summary = make_reader(f).get_summary()
        assert summary is not None
        chunk = summary.chunk_indexes[0]
        flipped = bytearray(data)
        flipped[chunk.chunk_start_offset + chunk.chunk_length - 40] ^= 0x10
        bad = tmp_path / f"{name}_flipped.mcap"
        bad.write_bytes(bytes(flipped))
        assert not verify_log(bad).ok
        with pytest.raises(LogFormatError):
            read_log(bad)


def test_scenario_compression_keys(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from dynarm_cli.cli.main import main
    from dynarm_cli.errors import ScenarioError
    from dynarm_cli.scenario import load_scenario
    from tests.conftest import ROOT

    src = (ROOT / "scenarios" / "fig5_case_C.yaml").read_text(encoding="utf-8")
    for keys, pattern in (
        ("log:\n  compression: gzip\n", r"log\.compression.*zstd.*lz4.*none"),
        (
            "log:\n  compression: lz4\n  compression_level: 1\n",
            r"log\.compression_level.*zstd only",
        ),
        ("log:\n  compression_level: 30\n", r"log\.compression_level.*22"),
    ):
        bad = tmp_path / "bad.yaml"
        bad.write_text(src + keys, encoding="utf-8")
        with pytest.raises(ScenarioError, match=pattern):
            load_scenario(bad)
        assert main(["plan", str(bad), "-o", str(tmp_path / "out")]) != 0
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "log.compression" in err[0]
        assert not (tmp_path / "out").exists()
    good = tmp_path / "good.yaml"
    good.write_text(src + "log:\n  compression: zstd\n  compression_level: -3\n", encoding="utf-8")
    s = load_scenario(good)
    assert (s.log.compression, s.log.compression_level) == ("zstd", -3)
    default = load_scenario(ROOT / "scenarios" / "fig5_case_C.yaml").log
    assert (default.compression, default.compression_level) == ("zstd", None)


@pytest.mark.parametrize("when", ["before", "after"])
def test_a_signal_inside_a_templated_step_keeps_the_step_whole_or_out(
    flight: tuple[LogMeta, list[FlightStepRecord]],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    when: str,
) -> None:
    """No per-step critical section: a SIGINT raised just before the step's compiled call
    leaves the step out, one just after it keeps it; the partial log's ``steps`` equals every
    channel's message count either way (chunks of 3000 bytes: the signal also meets finishes)."""
    import signal

    from dynarm_cli.interrupts import Interrupted, handle_signals
    from dynarm_cli.log import step_template
    from dynarm_cli.log.mcap_writer import partial_log_path

    meta, recs = flight
    kernel = step_template.put_step
    calls: list[int] = []

    def interrupted(*args: Any) -> int:
        calls.append(1)
        if len(calls) == 20 and when == "before":
            signal.raise_signal(signal.SIGINT)
        done: int = kernel(*args)
        if len(calls) == 20 and when == "after":
            signal.raise_signal(signal.SIGINT)
        return done

    monkeypatch.setattr(step_template, "put_step", interrupted)
    path = tmp_path / "sim.mcap"
    with pytest.raises(Interrupted), handle_signals():
        write_flight(path, meta, recs, keep_partial=True, chunk_size=3000)
    log = read_log(partial_log_path(path))
    # step 0 takes the ordinary path (the template is found on it); compiled call k writes step k
    assert not log.complete and log.n_steps == (20 if when == "before" else 21)
    assert_log_equals(log, meta, recs[: log.n_steps])
    with open(partial_log_path(path), "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None
    assert set(summary.statistics.channel_message_counts.values()) == {log.n_steps}


def test_store_cuts_after_the_first_message_past_the_chunk_size() -> None:
    import io

    writer = ChunkedWriter(io.BytesIO(), compression="none", level=None, chunk_size=100)
    writer.start()
    store = ChunkStore(writer)
    assert store.cut() is None
    store._put_bytes(b"x" * 150)  # records without messages (schemas) past the size
    assert store.cut() is None
    store.add_messages([(1, b"y" * 10), (1, b"z" * 10)], 5, 0)  # the first one ends past it
    assert writer._Writer__statistics.chunk_count == 1  # type: ignore[attr-defined]
    assert (store.count, store.fill) == (1, 41)  # the second message opens the next chunk
