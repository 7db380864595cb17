"""MCAP framing: the magic that opens and closes every complete MCAP file.

Shared by the reader of dynarm logs (:mod:`dynarm_cli.log.mcap_reader`) and the detection of
recorded runs (:mod:`dynarm_cli.runs.sources.detect`), so both call a cut file the same.
"""

from __future__ import annotations

from typing import IO

__all__ = ["MCAP_MAGIC", "mcap_truncation"]

#: MCAP magic, at the start and at the end of every complete file.
MCAP_MAGIC = b"\x89MCAP0\r\n"


def mcap_truncation(f: IO[bytes]) -> str | None:
    """What is wrong with the end of an open MCAP file (``"is truncated ..."``, to follow the
    file's name in a message), or ``None`` when it ends with the MCAP magic. Leaves ``f`` at its
    start."""
    f.seek(0, 2)
    size = f.tell()
    problem = None
    if size < 2 * len(MCAP_MAGIC):
        problem = "is truncated (shorter than an MCAP header and footer)"
    else:
        f.seek(size - len(MCAP_MAGIC))
        if f.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            problem = (
                "is truncated or was not closed (no MCAP end magic); a recording that was "
                "killed leaves such a file: `mcap recover` can rebuild it"
            )
    f.seek(0)
    return problem
