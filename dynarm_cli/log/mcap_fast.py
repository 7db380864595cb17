"""Message records of MCAP chunks without the ``mcap`` library's per-message Python layers.

A dynarm log holds one message per channel per control step (13+ per step); the ``mcap``
library writes and reads each through several Python calls (a ``Message`` object, a record
builder writing 7 fields one ``struct.pack`` at a time, ~20 µs per message to write and read
back). Both directions here do the same work in one ``struct`` call per message:

* :class:`ChunkAppender` appends messages to an ``mcap.writer.Writer``'s open chunk, keeping the
  writer's chunk builder, message indices and statistics exactly as ``Writer.add_message`` does
  (the file is byte for byte the same; a test checks it); the writer still writes everything
  else (chunks, compression, indices, summary, CRCs). It needs the writer's internals of the
  ``mcap`` versions it was checked against (:meth:`ChunkAppender.supports`), else the caller
  keeps ``add_message``.
* :func:`iter_chunk_messages` yields ``(channel id, log time, sequence, data)`` of every message
  in file order from the chunks a summary indexes, decompressing and checking each chunk's CRC as
  ``mcap``'s reader does.

Record layouts: MCAP specification, https://mcap.dev/spec (opcodes 0x05 Message, 0x06 Chunk).
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterator
from typing import Any

OP_MESSAGE = 0x05
OP_CHUNK = 0x06
_RECORD = struct.Struct("<BQ")
_MESSAGE_HEAD = struct.Struct("<BQHIQQ")  # opcode, length, channel, sequence, log, publish time
_MESSAGE_FIELDS = struct.Struct("<HIQ")
_CHUNK_HEAD = struct.Struct("<QQQI")  # start time, end time, uncompressed size, uncompressed crc
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")


class ChunkCRCError(ValueError):
    """A chunk's records do not match its uncompressed CRC."""


class ChunkAppender:
    """``Writer.add_message`` for many messages of one time stamp, in one call (module doc)."""

    def __init__(self, writer: Any) -> None:
        self._writer = writer
        self._stats = writer._Writer__statistics
        self._chunk_size = writer._Writer__chunk_size
        self._finalize = writer._Writer__finalize_chunk
        self._builder = writer._Writer__chunk_builder
        self._index_type = _message_index_type()

    @staticmethod
    def supports(writer: Any) -> bool:
        """Whether ``writer`` (an ``mcap.writer.Writer``) has the chunked layout this expects."""
        builder = getattr(writer, "_Writer__chunk_builder", None)
        return (
            builder is not None
            and hasattr(writer, "_Writer__statistics")
            and hasattr(writer, "_Writer__chunk_size")
            and hasattr(writer, "_Writer__finalize_chunk")
            and hasattr(builder, "message_indices")
            and hasattr(builder, "num_messages")
            and hasattr(getattr(builder, "record_writer", None), "_buffer")
        )

    def add_messages(self, messages: list[tuple[int, bytes]], time_ns: int, sequence: int) -> None:
        """Append ``(channel id, data)`` messages logged and published at ``time_ns`` [ns]."""
        stats, builder = self._stats, self._builder
        counts = stats.channel_message_counts
        pack = _MESSAGE_HEAD.pack
        buf = builder.record_writer._buffer
        offset = buf.tell()
        size = 31 * len(messages) + sum([len(data) for _, data in messages])
        if messages and offset + size <= self._chunk_size:
            # The step fits the open chunk: add_message's bookkeeping once, one write.
            _count_messages(stats, builder, time_ns, len(messages))
            indices = builder.message_indices
            parts = []
            for channel_id, data in messages:
                counts[channel_id] += 1
                index = indices.get(channel_id)
                if not index:
                    index = indices[channel_id] = self._index_type(
                        channel_id=channel_id, records=[]
                    )
                index.records.append((time_ns, offset))
                parts.append(
                    pack(OP_MESSAGE, 22 + len(data), channel_id, sequence, time_ns, time_ns)
                )
                parts.append(data)
                offset += 31 + len(data)
            buf.write(b"".join(parts))  # ends at or below the chunk size: no chunk to finish
            return
        for channel_id, data in messages:
            if stats.message_count == 0:
                stats.message_start_time = time_ns
            else:
                stats.message_start_time = min(time_ns, stats.message_start_time)
            stats.message_end_time = max(time_ns, stats.message_end_time)
            counts[channel_id] += 1
            stats.message_count += 1
            if builder.num_messages == 0:
                builder.message_start_time = time_ns
            else:
                builder.message_start_time = min(builder.message_start_time, time_ns)
            builder.message_end_time = max(builder.message_end_time, time_ns)
            buf = builder.record_writer._buffer
            index = builder.message_indices.get(channel_id)
            if not index:
                index = builder.message_indices[channel_id] = self._index_type(
                    channel_id=channel_id, records=[]
                )
            offset = buf.tell()
            index.records.append((time_ns, offset))
            builder.num_messages += 1
            buf.write(pack(OP_MESSAGE, 22 + len(data), channel_id, sequence, time_ns, time_ns))
            buf.write(data)
            if offset + 31 + len(data) > self._chunk_size:
                self._finalize()


def _message_index_type() -> Any:
    """``mcap.records.MessageIndex`` whose ``write`` packs all its (time, offset) entries in
    one ``struct`` call instead of two ``write8`` calls each (the same bytes)."""
    from mcap.opcode import Opcode
    from mcap.records import MessageIndex

    class PackedMessageIndex(MessageIndex):
        def write(self, stream: Any) -> None:
            n = len(self.records)
            stream.start_record(Opcode.MESSAGE_INDEX)
            stream.write(struct.pack("<HI", self.channel_id, n * 16))
            stream.write(struct.pack(f"<{2 * n}Q", *[v for pair in self.records for v in pair]))
            stream.finish_record()

    return PackedMessageIndex


def _decompress(compression: str, data: bytes | memoryview, size: int) -> bytes:
    if compression == "zstd":
        import zstandard

        out: bytes = zstandard.decompress(bytes(data), size)
        return out
    if compression == "lz4":
        import lz4.frame

        out = lz4.frame.decompress(bytes(data))
        return out
    if compression == "":
        return bytes(data)
    raise ValueError(f"unsupported chunk compression {compression!r}")


def iter_chunk_messages(
    buf: bytes | memoryview, chunk_offsets: list[int], channel_ids: set[int]
) -> Iterator[tuple[int, int, int, bytes]]:
    """``(channel id, log time [ns], sequence, data)`` of the messages on ``channel_ids`` in the
    chunks starting at ``chunk_offsets`` (bytes into ``buf``, the whole file), in file order.

    Raises ``ValueError`` (:class:`ChunkCRCError` for a CRC mismatch) or ``struct.error`` on a
    malformed chunk; the caller names the file.
    """
    view = memoryview(buf)  # released at the end: the caller may close an mmap
    try:
        for start in sorted(chunk_offsets):
            opcode, length = _RECORD.unpack_from(view, start)
            if opcode != OP_CHUNK:
                raise ValueError(f"no chunk record at byte {start}")
            p = start + 9
            _, _, size, crc = _CHUNK_HEAD.unpack_from(view, p)
            p += _CHUNK_HEAD.size
            (name_len,) = _U32.unpack_from(view, p)
            p += 4
            compression = bytes(view[p : p + name_len]).decode("utf-8")
            p += name_len
            (records_len,) = _U64.unpack_from(view, p)
            p += 8
            if p + records_len > start + 9 + length:
                raise ValueError(f"chunk at byte {start} is longer than its record")
            data = _decompress(compression, view[p : p + records_len], size)
            if crc != 0 and zlib.crc32(data) != crc:
                raise ChunkCRCError(f"chunk at byte {start}: CRC mismatch")
            pos, end = 0, len(data)
            unpack_record, unpack_fields = _RECORD.unpack_from, _MESSAGE_FIELDS.unpack_from
            while pos < end:
                opcode, length = unpack_record(data, pos)
                if opcode == OP_MESSAGE:
                    if length < 22:
                        raise ValueError(
                            f"chunk at byte {start}: a message record of {length} bytes"
                        )
                    channel_id, sequence, log_time = unpack_fields(data, pos + 9)
                    if channel_id in channel_ids:
                        yield channel_id, log_time, sequence, data[pos + 31 : pos + 9 + length]
                pos += 9 + length
            if pos != end:
                raise ValueError(f"chunk at byte {start}: a record runs past the chunk's end")
    finally:
        view.release()


def _count_messages(stats: Any, builder: Any, time_ns: int, count: int) -> None:
    """``Writer.add_message``'s statistics and chunk bookkeeping for ``count`` messages at
    ``time_ns`` [ns], done once (the file's statistics and the open chunk's time range)."""
    if stats.message_count == 0:
        stats.message_start_time = time_ns
    else:
        stats.message_start_time = min(time_ns, stats.message_start_time)
    stats.message_end_time = max(time_ns, stats.message_end_time)
    stats.message_count += count
    if builder.num_messages == 0:
        builder.message_start_time = time_ns
    else:
        builder.message_start_time = min(builder.message_start_time, time_ns)
    builder.message_end_time = max(builder.message_end_time, time_ns)
    builder.num_messages += count
