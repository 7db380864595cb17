"""Which source a recorded run comes from, from the file content (not the name).

* a dynarm MCAP log (an MCAP file with the ``dynarm`` metadata record);
* a ROS 2 bag: a bag directory (``metadata.yaml`` + sqlite3 ``.db3`` or ``.mcap`` storage, split
  bags included), or a bare ``.mcap`` / ``.db3`` file;
* a ROS 1 ``.bag`` file (v2.0, indexed).
"""

from __future__ import annotations

from pathlib import Path

from dynarm_cli.ingest.errors import BagReadError
from dynarm_cli.log.mcap_file import MCAP_MAGIC, mcap_truncation

FORMAT_DYNARM = "dynarm"
FORMAT_ROS1 = "ros1"
FORMAT_ROS2 = "ros2"

SQLITE_MAGIC = b"SQLite format 3\x00"
ROS1_MAGIC = b"#ROSBAG V2.0"
_ALLOWED_INPUTS = (
    "a dynarm .mcap log, a ROS 2 bag directory, a ROS 2 .mcap or .db3 file, a ROS 1 .bag file"
)


def _fail(path: Path | str, problem: str) -> BagReadError:
    return BagReadError(f"{path}: {problem}".replace("\n", " "))


def _mcap_complete(path: Path) -> None:
    """Raise when an MCAP file lacks its end magic (truncated or never closed)."""
    with open(path, "rb") as f:
        problem = mcap_truncation(f)
    if problem is not None:
        raise _fail(path, problem)


def _is_dynarm_mcap(path: Path) -> bool:
    """Whether an MCAP file carries dynarm's ``dynarm`` metadata record."""
    from mcap.reader import make_reader

    from dynarm_cli.log.channels import METADATA_NAME

    try:
        with open(path, "rb") as f:
            summary = make_reader(f).get_summary()
    except Exception as exc:
        raise _fail(path, f"is corrupt ({type(exc).__name__}: {exc})") from exc
    if summary is None:
        return False
    return any(m.name == METADATA_NAME for m in summary.metadata_indexes)


def detect_format(path: Path) -> str:
    """``dynarm``, ``ros1`` or ``ros2`` from the content of ``path``.

    Raises:
        BagReadError: missing, empty, unknown, truncated (MCAP) or misnamed input.
    """
    path = Path(path)
    if not path.exists():
        raise _fail(path, "file not found")
    if path.is_dir():
        if (path / "metadata.yaml").is_file():
            for storage in sorted(path.glob("*.mcap")):
                _mcap_complete(storage)
            return FORMAT_ROS2
        raise _fail(path, f"is a directory without metadata.yaml (allowed: {_ALLOWED_INPUTS})")
    try:
        with open(path, "rb") as f:
            head = f.read(16)
    except OSError as exc:
        raise _fail(path, f"cannot open: {exc.strerror}") from exc
    if not head:
        raise _fail(path, "is empty")
    if head.startswith(ROS1_MAGIC):
        if path.suffix != ".bag":
            raise _fail(
                path,
                "is a ROS 1 bag without the .bag suffix; rename it (an unfinished "
                "'.bag.active' recording also needs `rosbag reindex`)",
            )
        return FORMAT_ROS1
    if head.startswith(b"#ROSBAG"):
        raise _fail(path, f"has an unsupported ROS 1 bag version ({head[:12]!r}; allowed: V2.0)")
    if head.startswith(MCAP_MAGIC):
        _mcap_complete(path)
        if _is_dynarm_mcap(path):
            return FORMAT_DYNARM
        if path.suffix != ".mcap":
            raise _fail(path, "is an MCAP file without the .mcap suffix; rename it")
        return FORMAT_ROS2
    if head.startswith(SQLITE_MAGIC):
        if path.suffix != ".db3":
            raise _fail(path, "is a sqlite3 file without the .db3 suffix; rename it")
        return FORMAT_ROS2
    raise _fail(path, f"is not a bag or dynarm log (unknown content; allowed: {_ALLOWED_INPUTS})")
