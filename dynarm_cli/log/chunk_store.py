"""The MCAP writer of a dynarm log: chunk compression with a level, and an open chunk in numpy.

``mcap.writer.Writer`` keeps the open chunk in a ``BytesIO`` with one Python tuple per message
for its message index, and compresses every chunk with the library's default zstd level. Two
additions here, each writing the bytes the library would for the same records:

* :class:`ChunkedWriter` — the ``Writer`` whose chunk finish (``__finalize_chunk``) compresses
  with a chosen method and level (:data:`COMPRESSIONS`; zstd level 3 gives the library's bytes)
  and can take the open chunk from a :class:`ChunkStore`;
* :class:`ChunkStore` — the open chunk as one preallocated ``uint8`` buffer plus an ``int64``
  table of its messages (channel, log time, offset, end), filled by :func:`~dynarm_cli.log.chunk_kernels.put_step` (one
  compiled call writes a whole templated step: the flight log's fast path,
  :class:`~dynarm_cli.log.step_template.StepTemplate`; the compiled kernels are in
  :mod:`~dynarm_cli.log.chunk_kernels`) or by :meth:`ChunkStore.add_messages`
  (``ChunkAppender.add_messages``' signature, for every other step). The file's statistics
  and the chunk's message indices are computed from the table when the chunk is finished. A step
  that crosses the chunk size is cut where ``Writer.add_message`` would cut it: after the first
  message that ends past the size.

Both rely on the ``Writer``'s private members of the ``mcap`` versions checked
(:meth:`ChunkStore.supports`, mcap 1.6); :class:`ChunkedWriter` needs them only for a level
other than the library's (checked at construction).
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Callable
from typing import IO, Any

import numpy as np
from mcap.opcode import Opcode
from mcap.records import Chunk, ChunkIndex
from mcap.writer import CompressionType, IndexType
from mcap.writer import Writer as McapWriter
from numpy.typing import NDArray

from dynarm_cli.interrupts import deferred_signals
from dynarm_cli.log.mcap_fast import OP_MESSAGE

#: The chunk compressions of a dynarm log (scenario key ``log.compression``).
COMPRESSIONS: tuple[str, ...] = ("zstd", "lz4", "none")
_TYPES = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
#: zstd levels accepted (negative: zstd's fast levels; 3 is the library's default).
ZSTD_LEVELS = range(-7, 23)
ZSTD_LIBRARY_LEVEL = 3
_HEADER = struct.Struct("<BQHIQQ")  # opcode, length, channel, sequence, log time, publish time
_INDEX_HEAD = struct.Struct("<BQHI")  # opcode, record length, channel, entries length
# rows of the message table
_CHANNEL, _TIME, _OFFSET, _END = range(4)


def compressor(compression: str, level: int | None) -> Callable[[Any], Any]:
    """The chunk compressor of ``compression`` (:data:`COMPRESSIONS`) at ``level`` (zstd only;
    ``None``: the library's level)."""
    if compression == "zstd":
        import zstandard

        zstd = zstandard.ZstdCompressor(level=ZSTD_LIBRARY_LEVEL if level is None else level)
        return zstd.compress
    if compression == "lz4":
        import lz4.frame

        compress: Callable[[Any], Any] = lz4.frame.compress
        return compress
    return _stored


def _stored(data: Any) -> Any:
    """The records of an uncompressed chunk, as they are."""
    return data


def open_writer(
    stream: IO[bytes], *, compression: str, level: int | None, **kwargs: Any
) -> McapWriter:
    """A :class:`ChunkedWriter` on ``stream``; the library's ``Writer`` where its private members
    differ (another ``mcap`` version), which compresses zstd at the library's level only.

    Raises:
        ValueError: a zstd level other than the library's on such a version.
    """
    writer = ChunkedWriter(stream, compression=compression, level=level, **kwargs)
    if ChunkedWriter.supports(writer):
        return writer
    if level not in (None, ZSTD_LIBRARY_LEVEL):  # pragma: no cover - another mcap version
        raise ValueError(f"zstd level {level}: this mcap version compresses at level 3 only")
    return McapWriter(stream, compression=_TYPES[compression], **kwargs)  # pragma: no cover


class ChunkedWriter(McapWriter):
    """``mcap.writer.Writer`` compressing chunks at a chosen level (module doc).

    Args:
        stream: the output, as for ``Writer``.
        compression: one of :data:`COMPRESSIONS`.
        level: zstd level (:data:`ZSTD_LEVELS`), ``None`` for the library's (3).
        **kwargs: the other ``Writer`` arguments.
    """

    def __init__(
        self, stream: IO[bytes], *, compression: str, level: int | None, **kwargs: Any
    ) -> None:
        super().__init__(stream, compression=_TYPES[compression], **kwargs)
        self._compression_name = "" if compression == "none" else compression
        self._compress = compressor(compression, level)
        #: the open chunk when a :class:`ChunkStore` holds it (else the library's builder)
        self.store: ChunkStore | None = None

    @staticmethod
    def supports(writer: Any) -> bool:
        """Whether ``writer`` has the private members the chunk finish below uses."""
        return all(
            hasattr(writer, f"_Writer__{name}")
            for name in (
                "chunk_builder", "statistics", "record_builder", "stream", "flush",
                "chunk_indices", "index_types", "enable_crcs", "chunk_size",
            )
        )  # fmt: skip

    def _Writer__finalize_chunk(self) -> None:  # noqa: N802 - overrides the library's method
        """The library's chunk finish, compressing with :attr:`_compress`; with a
        :attr:`store`, every message it holds (the writer's ``finish``)."""
        lib: Any = self  # the library's private members
        builder = lib._Writer__chunk_builder
        if not builder:
            return
        if self.store is not None:
            self.finish_chunks(final=True)
            return
        if builder.num_messages == 0:
            return
        start_time, end_time = builder.message_start_time, builder.message_end_time
        self._write_chunk(builder.end(), start_time, end_time, None)
        builder.reset()

    def finish_chunks(self, *, final: bool) -> None:
        """Write the :attr:`store`'s chunks that end past the chunk size, cut where
        ``Writer.add_message`` cuts (``final``: then the rest as the last chunk)."""
        store = self.store
        assert store is not None
        while True:
            cut = store.cut()
            if cut is None:
                if not final or store.count == 0:
                    return
                cut = store.count
            data, start_time, end_time, index = store.take_chunk(cut)
            self._write_chunk(data, start_time, end_time, index)
            store.chunk_written()

    def _write_chunk(
        self,
        chunk_data: Any,
        start_time: int,
        end_time: int,
        index: tuple[bytes, list[tuple[int, int]]] | None,
    ) -> None:
        """The rest of the library's chunk finish: the chunk record, its message indices (the
        store's ``index`` records and their offsets; ``None``: the chunk builder's), the chunk
        index and the statistics' chunk count."""
        lib: Any = self
        lib._Writer__statistics.chunk_count += 1
        compressed = self._compress(chunk_data)
        chunk = Chunk(
            compression=self._compression_name,
            data=compressed,
            message_start_time=start_time,
            message_end_time=end_time,
            uncompressed_crc=zlib.crc32(chunk_data) if lib._Writer__enable_crcs else 0,
            uncompressed_size=len(chunk_data),
        )
        records = lib._Writer__record_builder
        stream = lib._Writer__stream
        lib._Writer__flush()
        chunk_start_offset = stream.tell()
        chunk.write(records)
        chunk_index = ChunkIndex(
            message_start_time=chunk.message_start_time,
            message_end_time=chunk.message_end_time,
            chunk_start_offset=chunk_start_offset,
            chunk_length=records.count,
            message_index_offsets={},
            message_index_length=0,
            compression=chunk.compression,
            compressed_size=len(compressed),
            uncompressed_size=chunk.uncompressed_size,
        )
        lib._Writer__flush()
        index_start = stream.tell()
        if lib._Writer__index_types & IndexType.MESSAGE:
            if index is not None:
                blob, offsets = index
                for channel_id, at in offsets:
                    chunk_index.message_index_offsets[channel_id] = index_start + at
                records.write(blob)
            else:
                for channel_id, message_index in lib._Writer__chunk_builder.message_indices.items():
                    chunk_index.message_index_offsets[channel_id] = index_start + records.count
                    message_index.write(records)
        chunk_index.message_index_length = records.count
        lib._Writer__flush()
        lib._Writer__chunk_indices.append(chunk_index)


class ChunkStore:
    """The open chunk of a :class:`ChunkedWriter`: its bytes and its message table (module doc).

    Args:
        writer: the writer (its :attr:`ChunkedWriter.store` is set to this store).
        step_bytes: the largest step expected [bytes] (the buffer grows for a larger one).
    """

    def __init__(self, writer: ChunkedWriter, step_bytes: int = 1 << 16) -> None:
        self._writer = writer
        lib: Any = writer  # the library's private members
        self._builder = lib._Writer__chunk_builder
        self._stats = lib._Writer__statistics
        self.chunk_size = int(lib._Writer__chunk_size)
        self.buf = np.zeros(self.chunk_size + step_bytes, dtype=np.uint8)
        self.table = np.zeros((1024, 4), dtype=np.int64)
        #: bytes and messages of the open chunk, steps written, last step's time [ns] (-1: none)
        #: (and the chunk size, for :func:`~dynarm_cli.log.chunk_kernels.put_step`)
        self.state = np.array([0, 0, 0, -1, self.chunk_size], dtype=np.int64)
        self._rest = (0, 0)  # (bytes, messages) of the chunk taken
        writer.store = self

    @property
    def fill(self) -> int:
        """Bytes of the open chunk."""
        return int(self.state[0])

    @property
    def count(self) -> int:
        """Messages of the open chunk."""
        return int(self.state[1])

    @staticmethod
    def supports(writer: Any) -> bool:
        """Whether ``writer`` is a :class:`ChunkedWriter` with the library members it needs."""
        builder = getattr(writer, "_Writer__chunk_builder", None)
        return (
            isinstance(writer, ChunkedWriter)
            and builder is not None
            and ChunkedWriter.supports(writer)
            and hasattr(getattr(builder, "record_writer", None), "_buffer")
            and hasattr(builder, "num_messages")
        )

    # -- filling -------------------------------------------------------------------------------

    def take_pending(self) -> None:
        """The records the library's chunk builder got meanwhile (schemas and channels
        registered) join the open chunk."""
        if self._builder.record_writer._buffer.tell():  # taken and put as one
            with deferred_signals():
                self._put_bytes(self._builder.record_writer.end())

    def reserve(self, size: int, messages: int) -> None:
        """Room for ``size`` more bytes and ``messages`` more messages (after
        :meth:`take_pending`)."""
        self.take_pending()
        if self.fill + size > self.buf.size:
            grown = np.zeros(2 * (self.fill + size), dtype=np.uint8)
            grown[: self.fill] = self.buf[: self.fill]
            self.buf = grown
        if self.count + messages > self.table.shape[0]:
            table = np.zeros((2 * (self.count + messages), 4), dtype=np.int64)
            table[: self.count] = self.table[: self.count]
            self.table = table

    def _put_bytes(self, data: bytes) -> None:
        if self.fill + len(data) > self.buf.size:
            grown = np.zeros(2 * (self.fill + len(data)), dtype=np.uint8)
            grown[: self.fill] = self.buf[: self.fill]
            self.buf = grown
        self.buf[self.fill : self.fill + len(data)] = np.frombuffer(data, dtype=np.uint8)
        self.state[0] += len(data)

    def add_messages(self, messages: list[tuple[int, bytes]], time_ns: int, sequence: int) -> None:
        """Append ``(channel id, data)`` messages logged and published at ``time_ns`` [ns], as
        ``Writer.add_message`` one after another would (the same chunks)."""
        size = sum([31 + len(data) for _, data in messages])
        self.reserve(size, len(messages))
        parts: list[bytes] = []
        fill, count, table = self.fill, self.count, self.table
        pack = _HEADER.pack
        for channel_id, data in messages:
            parts.append(pack(OP_MESSAGE, 22 + len(data), channel_id, sequence, time_ns, time_ns))
            parts.append(data)
            end = fill + 31 + len(data)
            table[count] = (channel_id, time_ns, fill, end)
            count += 1
            fill = end
        self.buf[self.fill : fill] = np.frombuffer(b"".join(parts), dtype=np.uint8)
        self.state[0], self.state[1] = fill, count
        if fill > self.chunk_size:
            self.finish_full_chunks()

    def finish_full_chunks(self) -> None:
        """Write the chunks that end past the chunk size (the last one stays open); a critical
        section."""
        with deferred_signals():
            self._writer.finish_chunks(final=False)

    def cut(self) -> int | None:
        """Messages of the chunk to finish: up to the first one ending past the chunk size
        (``Writer.add_message`` finishes the chunk after it), ``None`` when none does."""
        if self.fill <= self.chunk_size:
            return None
        crossing = self.table[: self.count, _END] > self.chunk_size
        if not crossing.any():  # only records without messages past the size: none to cut
            return None
        return int(np.argmax(crossing)) + 1

    # -- finishing -----------------------------------------------------------------------------

    def take_chunk(
        self, cut: int
    ) -> tuple[memoryview, int, int, tuple[bytes, list[tuple[int, int]]]]:
        """The chunk of the first ``cut`` messages: (records, start and end time [ns], (message
        index records, their (channel id, offset))), the statistics counted;
        :meth:`chunk_written` then drops it, the rest stays open."""
        self.reserve(0, 0)
        rows = self.table[:cut]
        end = int(rows[cut - 1, _END])
        data = self.buf.data[:end]  # read before the rest moves down
        from dynarm_cli.log.chunk_kernels import group_messages  # numba: not for --help

        order, counts, entries = group_messages(rows)
        start_time, end_time = int(rows[:, _TIME].min()), int(rows[:, _TIME].max())
        self._count(order, counts, start_time, end_time)
        blob: list[bytes] = []
        offsets: list[tuple[int, int]] = []
        at, row = 0, 0
        for channel_id, n in zip(order.tolist(), counts.tolist(), strict=True):
            offsets.append((channel_id, at))
            blob.append(_INDEX_HEAD.pack(Opcode.MESSAGE_INDEX, 6 + 16 * n, channel_id, 16 * n))
            blob.append(entries[row : row + n].tobytes())
            at += 15 + 16 * n
            row += n
        self._rest = (end, cut)
        return data, start_time, end_time, (b"".join(blob), offsets)

    def chunk_written(self) -> None:
        """Drop the finished chunk (:meth:`take_chunk`) from the buffer and the table."""
        end, cut = self._rest
        rest = self.fill - end
        self.buf[:rest] = self.buf[end : self.fill]
        kept = self.count - cut
        self.table[:kept] = self.table[cut : self.count]
        self.table[:kept, _OFFSET] -= end
        self.table[:kept, _END] -= end
        self.state[0], self.state[1] = rest, kept

    def _count(
        self, order: NDArray[np.int64], counts: NDArray[np.int64], start_time: int, end_time: int
    ) -> None:
        """``Writer.add_message``'s statistics for the finished chunk's messages (``counts``
        of the channels ``order``, in the order they first appear)."""
        stats = self._stats
        if stats.message_count == 0:
            stats.message_start_time = start_time
        else:
            stats.message_start_time = min(start_time, stats.message_start_time)
        stats.message_end_time = max(end_time, stats.message_end_time)
        stats.message_count += int(counts.sum())
        counted = stats.channel_message_counts
        for channel_id, n in zip(order.tolist(), counts.tolist(), strict=True):
            counted[channel_id] += n
