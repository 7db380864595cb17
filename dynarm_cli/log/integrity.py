"""Whole-file integrity checks of an MCAP log: the CRCs the ``mcap`` reader does not check.

The ``mcap`` Python reader (``make_reader(..., validate_crcs=True)``) checks the CRC of every
chunk it decompresses, but not the **data-section CRC** (``DataEnd.data_section_crc``, over every
byte from the start magic to the ``DataEnd`` record: header, chunks, message indexes, metadata,
attachments), not the **summary CRC** (``Footer.summary_crc``, over the summary section and the
footer's first fields) and not the **attachment CRC** (``Attachment.crc``). A flipped byte outside
the chunks' payload, e.g. in the ``scenario.yaml`` attachment or in the ``dynarm`` metadata,
therefore passes it. The functions here check these CRCs on a memory map of the file, and the
``scenario.yaml`` attachment against its sha256 (:func:`scenario_sha256`). A CRC stored as 0
means "not computed" (MCAP specification) and is not checked.

Every function returns problems as one-line strings (empty list: healthy) so that
:func:`~dynarm_cli.log.mcap_reader.read_log` can raise the first one and
:func:`~dynarm_cli.log.verify.verify_log` can list them all.
"""

from __future__ import annotations

import hashlib
import mmap
import struct
import zlib
from dataclasses import dataclass
from typing import TypeAlias

from dynarm_cli.log.mcap_file import MCAP_MAGIC

#: MCAP record opcodes used here (MCAP specification).
OP_FOOTER = 0x02
OP_MESSAGE = 0x05
OP_CHUNK = 0x06
OP_ATTACHMENT = 0x09
OP_DATA_END = 0x0F
#: Record header: opcode (1 byte) and record length (8 bytes).
RECORD_HEADER = 9
#: Footer record: header + summary_start (8) + summary_offset_start (8) + summary_crc (4).
FOOTER_RECORD = RECORD_HEADER + 8 + 8 + 4
#: DataEnd record: header + data_section_crc (4).
DATA_END_RECORD = RECORD_HEADER + 4


#: Bytes of a whole file: in memory or memory-mapped.
Buffer: TypeAlias = "bytes | memoryview | mmap.mmap"


def scenario_sha256(scenario_yaml: str) -> str:
    """Hex sha256 of the ``scenario.yaml`` attachment bytes (UTF-8 of the scenario text)."""
    return hashlib.sha256(scenario_yaml.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class FileLayout:
    """Where the sections of an MCAP file lie (byte offsets from the start of the file).

    Attributes:
        size: file size [bytes].
        footer_offset: start of the footer record.
        summary_start: start of the summary section (0: the file has none).
        summary_crc: CRC32 stored in the footer (0: not computed).
        data_end_offset: start of the ``DataEnd`` record (end of the data section).
        data_crc: CRC32 of the data section stored in ``DataEnd`` (0: not computed).
    """

    size: int
    footer_offset: int
    summary_start: int
    summary_crc: int
    data_end_offset: int
    data_crc: int


def file_layout(buf: Buffer) -> FileLayout | str:
    """Footer and ``DataEnd`` of a file that starts and ends with the MCAP magic.

    Returns:
        The layout, or a one-line problem when the footer or ``DataEnd`` record is malformed.
    """
    size = len(buf)
    footer_offset = size - len(MCAP_MAGIC) - FOOTER_RECORD
    if footer_offset < len(MCAP_MAGIC):
        return "is truncated (too short for an MCAP footer)"
    opcode, length, summary_start, _offsets, summary_crc = struct.unpack_from(
        "<BQQQI", buf, footer_offset
    )
    if opcode != OP_FOOTER or length != FOOTER_RECORD - RECORD_HEADER:
        return f"is corrupt (no MCAP footer record at byte {footer_offset})"
    if summary_start and not len(MCAP_MAGIC) + DATA_END_RECORD <= summary_start <= footer_offset:
        return f"is corrupt (footer: summary start {summary_start} lies outside the file)"
    data_end_offset = (summary_start or footer_offset) - DATA_END_RECORD
    if data_end_offset < len(MCAP_MAGIC):
        return "is corrupt (no room for the MCAP DataEnd record)"
    opcode, length, data_crc = struct.unpack_from("<BQI", buf, data_end_offset)
    if opcode != OP_DATA_END or length != DATA_END_RECORD - RECORD_HEADER:
        return f"is corrupt (no MCAP DataEnd record at byte {data_end_offset})"
    return FileLayout(
        size=size,
        footer_offset=footer_offset,
        summary_start=summary_start,
        summary_crc=summary_crc,
        data_end_offset=data_end_offset,
        data_crc=data_crc,
    )


def data_crc_problem(buf: Buffer, layout: FileLayout) -> str:
    """Check the data-section CRC (when it was written); ``""`` or a one-line problem."""
    if not layout.data_crc:
        return ""
    got = zlib.crc32(buf[: layout.data_end_offset])
    if got == layout.data_crc:
        return ""
    return (
        f"data section CRC mismatch (stored {layout.data_crc:#010x}, computed {got:#010x}): a "
        f"byte in 0-{layout.data_end_offset} (header, chunks, metadata, attachments) changed "
        "after the file was written"
    )


def summary_crc_problem(buf: Buffer, layout: FileLayout) -> str:
    """Check the summary CRC (when it was written); ``""`` or a one-line problem."""
    if not layout.summary_crc:
        return ""
    start = layout.summary_start or layout.footer_offset
    got = zlib.crc32(buf[start : layout.footer_offset + RECORD_HEADER + 8 + 8])
    if got == layout.summary_crc:
        return ""
    return (
        f"summary section CRC mismatch (stored {layout.summary_crc:#010x}, computed "
        f"{got:#010x}): the index (channels, counts, chunk offsets) changed after the file "
        "was written"
    )


def crc_problems(buf: Buffer, layout: FileLayout) -> list[str]:
    """Check the data-section CRC and the summary CRC (each only when it was written)."""
    return [p for p in (data_crc_problem(buf, layout), summary_crc_problem(buf, layout)) if p]


def attachment_crc_problem(buf: Buffer, offset: int, length: int, name: str) -> str:
    """Check the CRC of the attachment record at ``offset`` (``length`` bytes, as indexed).

    Returns:
        ``""`` when the CRC matches or was not written, else a one-line problem.
    """
    if offset < 0 or length < RECORD_HEADER + 4 or offset + length > len(buf):
        return f"attachment {name!r}: index points outside the file"
    if buf[offset] != OP_ATTACHMENT:
        return f"attachment {name!r}: no attachment record at byte {offset}"
    (stored,) = struct.unpack_from("<I", buf, offset + length - 4)
    if stored == 0:
        return ""
    got = zlib.crc32(buf[offset + RECORD_HEADER : offset + length - 4])
    if got != stored:
        return (
            f"attachment {name!r} CRC mismatch (stored {stored:#010x}, computed {got:#010x}): "
            "it changed after the file was written"
        )
    return ""


def scenario_hash_problem(name: str, data: bytes, expected: str | None) -> str:
    """Check the ``scenario.yaml`` attachment bytes against the metadata's sha256.

    Args:
        name: attachment name (for the message).
        data: attachment bytes.
        expected: hex sha256 from the metadata (``None``: a log written before the key existed,
            nothing to check).

    Returns:
        ``""`` when the hash matches or there is none, else a one-line problem with both hashes.
    """
    if expected is None:
        return ""
    got = hashlib.sha256(data).hexdigest()
    if got != expected:
        return (
            f"{name!r} attachment has sha256 {got}, but its metadata records {expected} "
            "(the scenario text changed after the log was written)"
        )
    return ""
