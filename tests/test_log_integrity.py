"""Integrity of dynarm logs: CRCs and the scenario hash on every read, ``verify_log`` /
``dynarm info --verify``, incomplete logs, and a property test over byte flips and truncations."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.writer import Writer as RawMcapWriter

from dynarm_cli.cli.main import main
from dynarm_cli.errors import LogFormatError, OutputWriteError
from dynarm_cli.log import read_log
from dynarm_cli.log.channels import CHANNELS, SCENARIO_SHA256_KEY
from dynarm_cli.log.verify import verify_log
from tests.test_log import assert_log_equals, copy_log, make_meta, make_records, write

N_STEPS = 20
#: (path, file bytes, [meta, records]) of the small real log
RealLog = tuple[Path, bytes, list[Any]]


@pytest.fixture(scope="module")
def real_log(tmp_path_factory: pytest.TempPathFactory) -> RealLog:
    """A small uncompressed log (so a flipped payload byte hits a chunk CRC, not zstd)."""
    meta = make_meta(4, 2)
    records = make_records(meta, N_STEPS, seed=3)
    path = write(
        tmp_path_factory.mktemp("integrity") / "run.mcap",
        meta,
        records,
        compression="none",
        chunk_size=4096,
    )
    return path, path.read_bytes(), [meta, records]


def _attachment_byte(data: bytes) -> int:
    """Offset of a byte inside the scenario.yaml attachment's text."""
    return data.index(b"duration: 1.0")


def _flip(src: bytes, offset: int, dst: Path, mask: int = 0x01) -> Path:
    data = bytearray(src)
    data[offset] ^= mask
    dst.write_bytes(bytes(data))
    return dst


# -- scenario hash and CRCs on every read -------------------------------------------------------


def test_flipped_attachment_byte_names_both_hashes(real_log: RealLog, tmp_path: Path) -> None:
    path, data, (meta, _) = real_log
    bad = _flip(data, _attachment_byte(data), tmp_path / "att.mcap")
    with pytest.raises(
        LogFormatError,
        match=r"att\.mcap: is corrupt: 'scenario\.yaml' attachment has sha256 [0-9a-f]{64}, "
        r"but its metadata records [0-9a-f]{64}",
    ) as err:
        read_log(bad)
    assert "\n" not in str(err.value)
    with open(path, "rb") as f:
        stored = next(m.metadata for m in make_reader(f).iter_metadata())[SCENARIO_SHA256_KEY]
    assert stored in str(err.value)
    assert meta.scenario_hash == "sha256:0123abcd"  # the run's own hash is a different key


def test_attachment_crc_guards_a_log_without_the_hash_key(
    real_log: RealLog,
    tmp_path: Path,
) -> None:
    """A log written before ``scenario_yaml_sha256`` existed (and without a data CRC, as the
    raw writer of copy_log writes it) still reads; a flipped attachment byte hits its CRC."""
    path, _, (meta, records) = real_log
    old = copy_log(
        path,
        tmp_path / "old.mcap",
        metadata=lambda d: {k: v for k, v in d.items() if k != SCENARIO_SHA256_KEY},
    )
    assert_log_equals(read_log(old), meta, records)
    old_bytes = old.read_bytes()
    bad = _flip(old_bytes, _attachment_byte(old_bytes), tmp_path / "old_att.mcap")
    with pytest.raises(LogFormatError, match=r"attachment 'scenario\.yaml' CRC mismatch"):
        read_log(bad)
    result = verify_log(old)
    assert result.ok, result.problems
    assert any(SCENARIO_SHA256_KEY in n for n in result.notes)
    assert any("no data-section CRC" in n for n in result.notes)


def test_flipped_metadata_byte_hits_the_data_crc(real_log: RealLog, tmp_path: Path) -> None:
    """The metadata record has no CRC of its own; the data-section CRC covers it."""
    _, data, _ = real_log
    offset = data.index(b'"thrust1"', data.index(b"rotor_names")) + 2
    bad = _flip(data, offset, tmp_path / "meta.mcap")
    with pytest.raises(LogFormatError, match=r"meta\.mcap: is corrupt: data section CRC mismatch"):
        read_log(bad)


def test_flipped_summary_byte_hits_the_summary_crc(real_log: RealLog, tmp_path: Path) -> None:
    path, data, _ = real_log
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    # a byte of the statistics record's message count (in the summary section)
    offset = data.rindex(b"/dynarm/joints")
    bad = _flip(data, offset + 3, tmp_path / "summ.mcap")
    with pytest.raises(LogFormatError, match=r"summary section CRC mismatch"):
        read_log(bad)


def test_bad_complete_flag_rejected(real_log: RealLog, tmp_path: Path) -> None:
    path, _, _ = real_log
    out = copy_log(path, tmp_path / "flag.mcap", metadata=lambda d: {**d, "complete": "maybe"})
    with pytest.raises(LogFormatError, match=r"bad 'complete' in its metadata: 'maybe'"):
        read_log(out)
    out = copy_log(path, tmp_path / "steps.mcap", metadata=lambda d: {**d, "steps": "-3"})
    with pytest.raises(LogFormatError, match=r"bad 'steps' in its metadata: -3 < 0"):
        read_log(out)
    out = copy_log(
        path,
        tmp_path / "nosteps.mcap",
        metadata=lambda d: {k: v for k, v in d.items() if k != "steps"},
    )
    with pytest.raises(LogFormatError, match=r"lacks key 'steps'"):
        read_log(out)


# -- incomplete logs ----------------------------------------------------------------------------


def _partial(d: dict[str, str], **changes: str) -> dict[str, str]:
    return {**d, "complete": "false", "error": "KeyboardInterrupt: ", **changes}


def test_partial_log_drops_the_half_written_step(real_log: RealLog, tmp_path: Path) -> None:
    """An interrupt between the channels of one step: some channels have one message more."""
    path, _, (meta, records) = real_log
    out = copy_log(
        path,
        tmp_path / "half.mcap",
        drop_last_of="/dynarm/rnea",
        metadata=lambda d: _partial(d, steps=str(N_STEPS - 1)),
    )
    log = read_log(out)
    assert not log.complete
    assert_log_equals(log, meta, records[: N_STEPS - 1])
    assert log.partial_note.startswith(f"dropped the half-written step {N_STEPS - 1}")
    result = verify_log(out)
    assert result.ok, result.problems
    assert any("incomplete log (complete = false)" in n for n in result.notes)
    assert any(n.startswith(f"a read gives {N_STEPS - 1} steps") for n in result.notes)


def test_partial_log_with_fewer_messages_than_its_steps(real_log: RealLog, tmp_path: Path) -> None:
    path, _, (meta, records) = real_log
    out = copy_log(path, tmp_path / "lost.mcap", metadata=lambda d: _partial(d, steps="31"))
    log = read_log(out)
    assert not log.complete
    assert_log_equals(log, meta, records)
    assert log.partial_note == f"the metadata counts 31 steps, the channels hold {N_STEPS}"


def test_partial_log_with_a_gap_is_rejected(real_log: RealLog, tmp_path: Path) -> None:
    """Step 5 missing on every channel: not a prefix, so not readable as a partial log."""
    path, _, _ = real_log
    out = tmp_path / "gap.mcap"
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        messages = list(reader.iter_messages(log_time_order=True))
        metadata = [dict(m.metadata) for m in reader.iter_metadata()]
        atts = list(reader.iter_attachments())
    with open(out, "wb") as f:
        w = RawMcapWriter(f)
        w.start(profile="ros2", library="test")
        sids = {
            k: w.register_schema(s.name, s.encoding, s.data) for k, s in summary.schemas.items()
        }
        cids = {
            k: w.register_channel(c.topic, c.message_encoding, sids[c.schema_id])
            for k, c in summary.channels.items()
        }
        for _s, ch, m in messages:
            if m.sequence != 5:
                w.add_message(cids[ch.id], m.log_time, m.data, m.publish_time, m.sequence)
        for a in atts:
            w.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
        w.add_metadata("dynarm", _partial(metadata[0], steps=str(N_STEPS - 1)))
        w.finish()
    with pytest.raises(
        LogFormatError, match=r"incomplete log whose channel /dynarm/joints does not hold the steps"
    ):
        read_log(out)


def test_complete_log_with_unequal_counts_still_rejected(real_log: RealLog, tmp_path: Path) -> None:
    path, _, _ = real_log
    out = copy_log(path, tmp_path / "short.mcap", drop_last_of="/dynarm/thrust")
    with pytest.raises(LogFormatError, match="inconsistent lengths: /dynarm/thrust has 19"):
        read_log(out)
    result = verify_log(out)
    assert f"/dynarm/thrust holds {N_STEPS - 1} messages, the metadata says steps = {N_STEPS}" in (
        result.problems
    )


# -- verify_log and `dynarm info --verify` --------------------------------------------------------


def test_verify_healthy_log(real_log: RealLog, capsys: pytest.CaptureFixture[str]) -> None:
    path, _, _ = real_log
    result = verify_log(path)
    assert result.ok and result.notes == ()
    assert result.steps == N_STEPS and result.complete is True
    assert dict(result.counts) == {c.topic: N_STEPS for c in CHANNELS if not c.optional}
    assert result.messages == N_STEPS * len(result.counts)
    assert main(["info", "--verify", str(path)]) == 0
    assert capsys.readouterr().out.strip().endswith("run.mcap: ok")


def test_verify_names_the_damaged_chunk(
    real_log: RealLog,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    path, data, _ = real_log
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    chunk = summary.chunk_indexes[1]
    bad = _flip(data, chunk.chunk_start_offset + chunk.chunk_length - 20, tmp_path / "chunk.mcap")
    result = verify_log(bad)
    assert any(p.startswith("data section CRC mismatch") for p in result.problems)
    assert any(
        p.startswith(f"chunk 1 at byte {chunk.chunk_start_offset} (t = ") and "CRC mismatch" in p
        for p in result.problems
    ), result.problems
    assert main(["info", "--verify", str(bad)]) == 1
    out = capsys.readouterr().out
    assert "chunk.mcap: problem: chunk 1 at byte" in out
    assert all("\n" not in p for p in result.problems)


def test_verify_truncated_and_unreadable(
    real_log: RealLog,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    _, data, _ = real_log
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    result = verify_log(cut)
    assert result.problems[0].startswith("is truncated or was not closed (no MCAP end magic)")
    assert main(["info", "--verify", str(cut)]) == 1
    with pytest.raises(LogFormatError, match=r"nope\.mcap: file not found"):
        verify_log(tmp_path / "nope.mcap")
    text = tmp_path / "text.mcap"
    text.write_text("not mcap\n")
    with pytest.raises(LogFormatError, match=r"text\.mcap: is not an MCAP file"):
        verify_log(text)
    capsys.readouterr()
    assert main(["info", "--verify", str(text)]) == 2
    assert "is not an MCAP file" in capsys.readouterr().err


# -- property test over byte flips and truncations ------------------------------------------------


@settings(
    max_examples=200,
    derandomize=True,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(offset=st.integers(min_value=0), bit=st.integers(min_value=0, max_value=7))
def test_every_byte_flip_is_caught(
    real_log: RealLog, tmp_path: Path, offset: int, bit: int
) -> None:
    """A single flipped bit anywhere: read_log raises LogFormatError (every byte of the file is
    covered by a magic, a CRC or the hash); verify_log reports it or calls the input unreadable."""
    _, data, _ = real_log
    bad = _flip(data, offset % len(data), tmp_path / "flip.mcap", 1 << bit)
    with pytest.raises(LogFormatError) as err:
        read_log(bad)
    assert "\n" not in str(err.value)
    try:
        result = verify_log(bad)
    except LogFormatError:
        return
    assert result.problems, f"flip at {offset % len(data)} not reported"


@settings(
    max_examples=60,
    derandomize=True,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(cut=st.integers(min_value=0))
def test_truncated_log_fails_with_one_line(real_log: RealLog, tmp_path: Path, cut: int) -> None:
    """A log cut off mid-write (no end magic, no metadata): one clear line, never a traceback."""
    _, data, _ = real_log
    short = tmp_path / "short.mcap"
    short.write_bytes(data[: cut % len(data)])
    with pytest.raises(LogFormatError) as err:
        read_log(short)
    assert "\n" not in str(err.value)
    try:
        result = verify_log(short)
    except LogFormatError:
        return
    assert result.problems


@settings(max_examples=40, derandomize=True, deadline=None)
@given(
    keep=st.lists(
        st.integers(min_value=0, max_value=N_STEPS), min_size=len(CHANNELS), max_size=len(CHANNELS)
    ),
    steps=st.integers(min_value=0, max_value=N_STEPS + 3),
)
def test_partial_logs_read_back_as_a_consistent_prefix(
    real_log: RealLog,
    tmp_path_factory: pytest.TempPathFactory,
    keep: list[int],
    steps: int,
) -> None:
    """An incomplete log whose channels were cut at arbitrary step counts reads back as the
    common prefix with equal counts on every channel, complete = false, equal to what was written."""
    path, _, (meta, records) = real_log
    out = tmp_path_factory.mktemp("partial") / "p.mcap"
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        messages = list(reader.iter_messages(log_time_order=False))
        metadata = dict(next(iter(reader.iter_metadata())).metadata)
        atts = list(reader.iter_attachments())
    limit = {c.topic: k for c, k in zip(CHANNELS, keep, strict=True)}
    with open(out, "wb") as f:
        w = RawMcapWriter(f)
        w.start(profile="ros2", library="test")
        sids = {
            k: w.register_schema(s.name, s.encoding, s.data) for k, s in summary.schemas.items()
        }
        cids = {
            k: w.register_channel(c.topic, c.message_encoding, sids[c.schema_id])
            for k, c in summary.channels.items()
        }
        for _s, ch, m in messages:
            if m.sequence < limit[ch.topic]:
                w.add_message(cids[ch.id], m.log_time, m.data, m.publish_time, m.sequence)
        for a in atts:
            w.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
        w.add_metadata("dynarm", _partial(metadata, steps=str(steps)))
        w.finish()
    log = read_log(out)
    n = min([steps, *(limit[c.topic] for c in CHANNELS if c.topic in limit and not c.optional)])
    assert not log.complete
    assert log.n_steps == n
    if n:
        assert_log_equals(log, meta, records[:n])
    assert all(
        len(getattr(log, name)) == n for name in ("q", "thrust", "ee_pos", "status", "flagged")
    )
    assert np.array_equal(log.t, [r.t for r in records[:n]])


def test_writer_interrupted_inside_a_step_finishes_the_step(tmp_path: Path) -> None:
    """The observed case: a SIGINT between the channels of step k of a keep_partial log left
    `/dynarm/tau_by_thrust has 2930 messages, /dynarm/joints has 2931` (and, inside a chunk
    flush, `is corrupt (EndOfFile)` or fewer messages than its metadata's steps). The signal is
    now held until the step is whole: the partial log has steps 0..7 and nothing half-written."""
    import signal

    from dynarm_cli.log import McapLogWriter

    meta = make_meta(4, 2, kind="sim")
    records = make_records(meta, 12, seed=5, sim=True)
    path = tmp_path / "sim.mcap"
    calls = 0
    written = 0
    with pytest.raises(KeyboardInterrupt), McapLogWriter(path, meta, keep_partial=True) as log:
        real_add = log._writer.add_message

        def add_then_interrupt(*args: Any) -> None:
            nonlocal calls
            calls += 1
            if calls == 7 * len(log._emitters) + 3:  # the 3rd channel of step 7
                signal.raise_signal(signal.SIGINT)
            real_add(*args)

        log._writer.add_message = add_then_interrupt  # type: ignore[method-assign]
        log._appender = None  # message by message through add_message (the appender: below)
        for rec in records:
            log.write_step(rec)
            written += 1
    assert written == 7  # the interrupt took effect when step 7 was complete
    assert [p.name for p in tmp_path.iterdir()] == ["sim.partial.mcap"]
    read = read_log(tmp_path / "sim.partial.mcap")
    assert not read.complete and read.error == "KeyboardInterrupt: "
    assert_log_equals(read, meta, records[:8])
    assert read.partial_note == ""
    assert verify_log(tmp_path / "sim.partial.mcap").ok


def test_writer_interrupted_inside_the_step_appender_finishes_the_step(tmp_path: Path) -> None:
    """The same with the appender that writes a whole step at once (log/mcap_fast.py)."""
    import signal

    from dynarm_cli.log import McapLogWriter

    meta = make_meta(4, 2, kind="sim")
    records = make_records(meta, 12, seed=5, sim=True)
    path = tmp_path / "sim.mcap"
    written = 0
    with pytest.raises(KeyboardInterrupt), McapLogWriter(path, meta, keep_partial=True) as log:
        assert log._appender is not None
        real_add = log._appender.add_messages

        def add_then_interrupt(messages: Any, t_ns: int, seq: int) -> None:
            if seq == 7:
                signal.raise_signal(signal.SIGINT)
            real_add(messages, t_ns, seq)

        log._appender.add_messages = add_then_interrupt  # type: ignore[method-assign]
        for rec in records:
            log.write_step(rec)
            written += 1
    assert written == 7
    read = read_log(tmp_path / "sim.partial.mcap")
    assert not read.complete
    assert_log_equals(read, meta, records[:8])


def test_writer_failing_inside_the_mcap_library_keeps_nothing(tmp_path: Path) -> None:
    """An error raised by the MCAP writer itself (a full disk) leaves the file in an unknown
    state: nothing is kept, not even with keep_partial, and no temporary file is left."""
    from dynarm_cli.log import McapLogWriter

    meta = make_meta(4, 2, kind="sim")
    records = make_records(meta, 12, seed=5, sim=True)
    calls = 0
    path = tmp_path / "sim.mcap"
    with (
        pytest.raises(OutputWriteError, match=r"sim\.mcap: cannot be written: No space left"),
        McapLogWriter(path, meta, keep_partial=True) as log,
    ):
        real_add = log._writer.add_message

        def add_then_fail(*args: Any) -> None:
            nonlocal calls
            calls += 1
            if calls == 5 * len(log._emitters) + 2:
                raise OSError(28, "No space left on device")
            real_add(*args)

        log._writer.add_message = add_then_fail  # type: ignore[method-assign]
        log._appender = None  # message by message through add_message
        for rec in records:
            log.write_step(rec)
    assert list(tmp_path.iterdir()) == []
