"""Verify a dynarm log byte by byte (``dynarm info --verify``).

Unlike ``dynarm info`` (index only) and :func:`~dynarm_cli.log.mcap_reader.read_log` (first
problem only), :func:`verify_log` reads the whole data section record by record, decompresses
every chunk and checks its CRC, recounts the messages of every channel, and compares all of it
with the summary section, the ``dynarm`` metadata (``steps``, ``complete``) and the
``scenario.yaml`` attachment's sha256. Every problem found is one line in
:attr:`LogVerification.problems`; facts that are not problems (an incomplete log, a log written
before a check existed) are :attr:`LogVerification.notes`.
"""

from __future__ import annotations

import io
import mmap
import struct
from dataclasses import dataclass
from pathlib import Path

from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import Attachment, Channel, Chunk, Message, Metadata
from mcap.stream_reader import CRCValidationError, breakup_chunk

from dynarm_cli.errors import LogFormatError
from dynarm_cli.log.channels import (
    CHANNELS,
    METADATA_NAME,
    SCENARIO_ATTACHMENT,
    SCENARIO_SHA256_KEY,
)
from dynarm_cli.log.integrity import (
    MCAP_MAGIC,
    OP_ATTACHMENT,
    OP_CHUNK,
    OP_DATA_END,
    OP_MESSAGE,
    RECORD_HEADER,
    Buffer,
    FileLayout,
    attachment_crc_problem,
    crc_problems,
    file_layout,
    scenario_hash_problem,
)
from dynarm_cli.log.mcap_decode import format_error

__all__ = ["LogVerification", "verify_log"]

_OP_CHANNEL = 0x04
_OP_METADATA = 0x0C
_NS = 1_000_000_000


@dataclass(frozen=True)
class LogVerification:
    """Result of :func:`verify_log`.

    Attributes:
        path: the file checked.
        problems: one line per problem found (empty: the log is healthy).
        notes: facts worth knowing that are not problems (incomplete log, checks not possible
            on an older file, what a read leaves out of a partial log).
        chunks: chunks read from the data section.
        counts: ``(topic, messages)`` per channel, counted in the chunks themselves.
        steps: ``steps`` of the ``dynarm`` metadata (``None`` when missing or malformed).
        complete: ``complete`` of the ``dynarm`` metadata (``None`` when missing or malformed).
    """

    path: str
    problems: tuple[str, ...]
    notes: tuple[str, ...]
    chunks: int
    counts: tuple[tuple[str, int], ...]
    steps: int | None
    complete: bool | None

    @property
    def ok(self) -> bool:
        """True when no problem was found."""
        return not self.problems

    @property
    def messages(self) -> int:
        """Messages counted in the chunks, all channels."""
        return sum(n for _, n in self.counts)


@dataclass
class _Scan:
    """What the linear read of the data section found."""

    chunks: int = 0
    damaged_chunks: int = 0
    topics: dict[int, str] | None = None
    counts: dict[int, int] | None = None
    metadata: dict[str, str] | None = None
    attachment: bytes | None = None

    def __post_init__(self) -> None:
        self.topics = {}
        self.counts = {}


def _window(chunk: Chunk) -> str:
    """Message time range of a chunk, ``t = a–b s``."""
    return f"t = {chunk.message_start_time / _NS:.3f}-{chunk.message_end_time / _NS:.3f} s"


def _scan_data(buf: Buffer, end: int, problems: list[str]) -> _Scan:
    """Read the records from after the start magic up to ``end``, checking each chunk's CRC.

    Stops at the ``DataEnd`` record, at ``end`` or at the first record that cannot be framed
    (its length runs past ``end``: the file is cut off or the length field is damaged).
    """
    scan = _Scan()
    assert scan.topics is not None and scan.counts is not None
    offset = len(MCAP_MAGIC)
    while offset < end:
        if offset + RECORD_HEADER > end:
            problems.append(f"the data section ends inside a record header at byte {offset}")
            break
        opcode, length = struct.unpack_from("<BQ", buf, offset)
        body_start, body_end = offset + RECORD_HEADER, offset + RECORD_HEADER + length
        if body_end > end:
            problems.append(
                f"record at byte {offset} (opcode {opcode:#04x}, {length} bytes) runs past "
                f"byte {end}: the file is cut off or the record is damaged; "
                "nothing after it can be read"
            )
            break
        if opcode == OP_DATA_END:
            break
        stream = ReadDataStream(io.BytesIO(buf[body_start:body_end]))
        try:
            if opcode == OP_CHUNK:
                _scan_chunk(Chunk.read(stream), offset, scan, problems)
            elif opcode == _OP_CHANNEL:
                channel = Channel.read(stream)
                scan.topics[channel.id] = channel.topic
            elif opcode == OP_MESSAGE:
                message = Message.read(stream, length)
                scan.counts[message.channel_id] = scan.counts.get(message.channel_id, 0) + 1
            elif opcode == _OP_METADATA:
                record = Metadata.read(stream)
                if record.name == METADATA_NAME:
                    scan.metadata = dict(record.metadata)
            elif opcode == OP_ATTACHMENT:
                att = Attachment.read(stream)
                problem = attachment_crc_problem(buf, offset, RECORD_HEADER + length, att.name)
                if problem:
                    problems.append(problem)
                if att.name == SCENARIO_ATTACHMENT:
                    scan.attachment = att.data
        except Exception as exc:
            problems.append(
                f"record at byte {offset} (opcode {opcode:#04x}) cannot be parsed "
                f"({type(exc).__name__}: {str(exc).strip() or 'damaged'})"
            )
        offset = body_end
    return scan


def _scan_chunk(chunk: Chunk, offset: int, scan: _Scan, problems: list[str]) -> None:
    """Decompress one chunk, check its CRC and count its messages."""
    assert scan.topics is not None and scan.counts is not None
    index = scan.chunks
    scan.chunks += 1
    try:
        records = breakup_chunk(chunk, validate_crc=True)
    except CRCValidationError as exc:
        problems.append(
            f"chunk {index} at byte {offset} ({_window(chunk)}): CRC mismatch (stored "
            f"{exc.expected:#010x}, computed {exc.actual:#010x}); its messages are damaged"
        )
        scan.damaged_chunks += 1
        return
    except Exception as exc:
        problems.append(
            f"chunk {index} at byte {offset} ({_window(chunk)}): cannot be decompressed or "
            f"parsed ({type(exc).__name__}: {str(exc).strip() or 'damaged'})"
        )
        scan.damaged_chunks += 1
        return
    for record in records:
        if isinstance(record, Message):
            scan.counts[record.channel_id] = scan.counts.get(record.channel_id, 0) + 1
        elif isinstance(record, Channel):
            scan.topics[record.id] = record.topic


def _check_summary(
    f: io.BufferedReader, scan: _Scan, counts: dict[str, int], problems: list[str]
) -> None:
    """Compare the summary's statistics and chunk index with what the chunks hold."""
    try:
        summary = make_reader(f).get_summary()
    except Exception as exc:
        problems.append(f"the summary section cannot be read ({type(exc).__name__}: {exc})")
        return
    if summary is None:
        problems.append("has no MCAP summary section (no index, no statistics)")
        return
    if len(summary.chunk_indexes) != scan.chunks:
        problems.append(
            f"the summary indexes {len(summary.chunk_indexes)} chunks, the data section holds "
            f"{scan.chunks}"
        )
    stats = summary.statistics
    if stats is None:
        problems.append("the summary has no statistics record (no message counts)")
        return
    if scan.damaged_chunks:  # one line, not one per channel: the damaged chunks are the cause
        problems.append(
            f"the readable chunks hold {sum(counts.values())} of the summary's "
            f"{stats.message_count} messages ({scan.damaged_chunks} chunk(s) damaged)"
        )
        return
    for cid, channel in sorted(summary.channels.items()):
        stated = int(stats.channel_message_counts.get(cid, 0))
        found = counts.get(channel.topic, 0)
        if stated != found:
            problems.append(
                f"{channel.topic}: the summary counts {stated} messages, the chunks hold {found}"
            )
    if int(stats.message_count) != sum(counts.values()):
        problems.append(
            f"the summary counts {stats.message_count} messages in all, the chunks hold "
            f"{sum(counts.values())}"
        )


def _check_metadata(
    scan: _Scan, counts: dict[str, int], problems: list[str], notes: list[str]
) -> tuple[int | None, bool | None]:
    """Check the ``dynarm`` metadata's ``steps``/``complete`` and the scenario attachment."""
    data = scan.metadata
    if data is None:
        problems.append(f"has no '{METADATA_NAME}' metadata record (not a dynarm log?)")
        return None, None
    complete: bool | None = None
    flag = data.get("complete", "true")
    if flag in ("true", "false"):
        complete = flag == "true"
    else:
        problems.append(f"metadata 'complete' is {flag!r} (allowed: true, false)")
    steps: int | None = None
    try:
        steps = int(data["steps"])
    except (KeyError, ValueError):
        problems.append(f"metadata 'steps' is {data.get('steps')!r}, not a count of steps")
    if complete is False:
        notes.append(f"incomplete log (complete = false): {data.get('error') or 'no error text'}")
    dynarm_topics = {c.topic for c in CHANNELS}
    # an incomplete log's channels may differ: the read's own note says what it leaves out
    if steps is not None and not scan.damaged_chunks and complete is not False:
        for topic, n in sorted(counts.items()):
            if topic in dynarm_topics and n != steps:
                problems.append(f"{topic} holds {n} messages, the metadata says steps = {steps}")
    if scan.attachment is None:
        problems.append(f"has no '{SCENARIO_ATTACHMENT}' attachment")
    elif SCENARIO_SHA256_KEY not in data:
        notes.append(
            f"the metadata has no {SCENARIO_SHA256_KEY} (a log written before it existed): "
            f"'{SCENARIO_ATTACHMENT}' is checked by its CRC only"
        )
    else:
        problem = scenario_hash_problem(
            SCENARIO_ATTACHMENT, scan.attachment, data[SCENARIO_SHA256_KEY]
        )
        if problem:
            problems.append(problem)
    return steps, complete


def _open(path: Path) -> io.BufferedReader:
    """Open ``path`` or raise for unreadable input (missing, a directory, not MCAP)."""
    if not path.exists():
        raise format_error(path, "file not found")
    if path.is_dir():
        raise format_error(path, "is a directory, not an MCAP file")
    try:
        f = open(path, "rb")  # noqa: SIM115 - closed by the caller
    except OSError as exc:
        raise format_error(path, f"cannot open: {exc.strerror}") from exc
    head = f.read(len(MCAP_MAGIC))
    if head != MCAP_MAGIC:
        f.close()
        raise format_error(path, "is empty" if not head else "is not an MCAP file (bad magic)")
    return f


def verify_log(path: Path) -> LogVerification:
    """Check every byte of a dynarm log that a checksum, a count or a hash covers.

    Checks, each problem one line: the end magic (a cut-off file); the footer and ``DataEnd``
    records; the data-section CRC and the summary CRC; every chunk's CRC (each chunk read and
    decompressed); the attachments' CRCs; the per-channel and total message counts of the
    summary against the chunks; the number of chunks indexed; the metadata's ``steps`` against
    every channel; ``complete``; the ``scenario.yaml`` attachment's sha256. When all of that
    holds, the log is read with :func:`~dynarm_cli.log.mcap_reader.read_log` (names, lengths,
    time stamps), whose error, if any, is the last problem.

    Raises:
        LogFormatError: the input cannot be read at all (missing, a directory, unreadable,
            empty, not an MCAP file).
    """
    from dynarm_cli.log.mcap_reader import read_log

    path = Path(path)
    problems: list[str] = []
    notes: list[str] = []
    with _open(path) as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as buf:
        size = len(buf)
        layout: FileLayout | None = None
        if size < 2 * len(MCAP_MAGIC) or buf[size - len(MCAP_MAGIC) :] != MCAP_MAGIC:
            problems.append(
                "is truncated or was not closed (no MCAP end magic): no summary, and the "
                f"'{METADATA_NAME}' metadata is written last, so the run cannot be read"
            )
        else:
            found = file_layout(buf)
            if isinstance(found, str):
                problems.append(found)
            else:
                layout = found
                problems.extend(crc_problems(buf, layout))
                if not layout.data_crc:
                    notes.append("no data-section CRC (a file written before dynarm stored it)")
        scan = _scan_data(buf, layout.data_end_offset if layout else size, problems)
        assert scan.topics is not None and scan.counts is not None
        counts: dict[str, int] = {}
        for cid, n in scan.counts.items():
            topic = scan.topics.get(cid, f"channel id {cid}")
            counts[topic] = counts.get(topic, 0) + n
        for topic in scan.topics.values():
            counts.setdefault(topic, 0)
        if layout is not None:
            f.seek(0)
            _check_summary(f, scan, counts, problems)
        steps, complete = _check_metadata(scan, counts, problems, notes)
    if not problems:
        try:
            log = read_log(path)
        except LogFormatError as exc:
            problems.append(str(exc).removeprefix(f"log {path}: "))
        else:
            if log.partial_note:
                notes.append(f"a read gives {log.n_steps} steps: {log.partial_note}")
    return LogVerification(
        path=str(path),
        problems=tuple(problems),
        notes=tuple(notes),
        chunks=scan.chunks,
        counts=tuple(sorted(counts.items())),
        steps=steps,
        complete=complete,
    )
