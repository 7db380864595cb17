"""log/mcap_fast.py: the step appender writes add_message's bytes; the chunk reader reads them."""

from __future__ import annotations

import struct
from pathlib import Path
from typing import Any

import pytest
from mcap.reader import make_reader

from dynarm_cli.errors import LogFormatError
from dynarm_cli.log import McapLogWriter, read_log
from dynarm_cli.log import mcap_writer as writer_module
from dynarm_cli.log.mcap_fast import ChunkAppender, ChunkCRCError, iter_chunk_messages
from tests.test_log import assert_log_equals, make_meta, make_records, write


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
@pytest.mark.parametrize("chunk_size", [1024 * 1024, 3000, 1])
def test_appender_writes_add_messages_bytes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, compression: str, chunk_size: int
) -> None:
    """Byte for byte the file of ``Writer.add_message``, whether or not a step crosses a chunk."""
    meta = make_meta(4, 2, kind="sim")
    records = make_records(meta, 60, seed=5, sim=True)
    kw: dict[str, Any] = {"compression": compression, "chunk_size": chunk_size}
    fast = write(tmp_path / "fast.mcap", meta, records, **kw)
    monkeypatch.setattr(writer_module.ChunkAppender, "supports", staticmethod(lambda w: False))
    slow = write(tmp_path / "slow.mcap", meta, records, **kw)
    assert fast.read_bytes() == slow.read_bytes()
    with McapLogWriter(tmp_path / "x.mcap", meta) as log:
        assert log._appender is None  # the patched check really took the library path


def test_chunk_reader_gives_the_mcap_readers_messages(tmp_path: Path) -> None:
    meta = make_meta(3, 3, kind="sim")
    records = make_records(meta, 40, seed=2, sim=True)
    path = write(tmp_path / "a.mcap", meta, records, chunk_size=2000)
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and len(summary.chunk_indexes) > 3
        expected = [
            (m.channel_id, m.log_time, m.sequence, m.data)
            for _, _, m in reader.iter_messages(log_time_order=False)
        ]
    buf = path.read_bytes()
    offsets = [c.chunk_start_offset for c in summary.chunk_indexes]
    got = list(iter_chunk_messages(buf, offsets, set(summary.channels)))
    assert got == expected
    assert_log_equals(read_log(path), meta, records)


def test_chunk_reader_checks_the_crc_and_the_records(tmp_path: Path) -> None:
    meta = make_meta(3, 3)
    records = make_records(meta, 10, seed=1)
    path = write(tmp_path / "a.mcap", meta, records, compression="none")
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    chunk = summary.chunk_indexes[0]
    buf = bytearray(path.read_bytes())
    ids = set(summary.channels)
    # a payload byte inside the (uncompressed) records: the chunk's CRC no longer matches
    flipped = bytearray(buf)
    flipped[chunk.chunk_start_offset + chunk.chunk_length - 10] ^= 0xFF
    with pytest.raises(ChunkCRCError, match=r"chunk at byte \d+: CRC mismatch"):
        list(iter_chunk_messages(bytes(flipped), [chunk.chunk_start_offset], ids))
    # not a chunk where the index points
    with pytest.raises(ValueError, match=r"no chunk record at byte 0"):
        list(iter_chunk_messages(bytes(buf), [0], ids))
    # a record length running past the chunk's end (CRC off, so the layout check is reached)
    records_start = chunk.chunk_start_offset + 9 + 28 + 4 + 8  # compression "" has length 0
    struct.pack_into("<I", buf, chunk.chunk_start_offset + 9 + 24, 0)  # uncompressed crc = 0
    struct.pack_into("<Q", buf, records_start + 1, 10**9)
    with pytest.raises(ValueError, match=r"runs past the chunk's end"):
        list(iter_chunk_messages(bytes(buf), [chunk.chunk_start_offset], ids))


def test_read_log_names_the_file_of_a_bad_chunk(tmp_path: Path) -> None:
    meta = make_meta(3, 3)
    path = write(tmp_path / "c.mcap", meta, make_records(meta, 10, seed=1), compression="none")
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    chunk = summary.chunk_indexes[0]
    buf = bytearray(path.read_bytes())
    buf[chunk.chunk_start_offset + chunk.chunk_length - 10] ^= 0xFF
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(buf))
    with pytest.raises(LogFormatError, match=r"bad\.mcap: is corrupt"):
        read_log(bad)


def test_appender_needs_a_chunked_writer(tmp_path: Path) -> None:
    from mcap.writer import Writer

    with open(tmp_path / "u.mcap", "wb") as f:
        assert not ChunkAppender.supports(Writer(f, use_chunking=False))
        assert ChunkAppender.supports(Writer(f))
