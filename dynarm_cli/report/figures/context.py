"""What the drawings of one report share: the snapshot cache and the skipped panels."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from dynarm_cli.log.records import LogData
from dynarm_cli.report.kinematics import Snapshot, SnapshotUnavailableError, robot_snapshots
from dynarm_cli.report.select import Skipped

if TYPE_CHECKING:
    from dynarm_cli.report.recorded import RecordedRun

#: Number of robot snapshots in Fig. 5(1).
SNAPSHOTS = 8


class CannotDrawError(Exception):
    """A figure cannot be drawn from its logs (the message is the reason)."""


@dataclass
class DrawContext:
    """Caches shared by the drawings of one report, what was skipped while drawing, and the
    bag-only data of each recorded robot run (``recorded``, by ``id`` of its log view)."""

    snapshots: dict[int, list[Snapshot] | str] = field(default_factory=dict)
    skipped: list[Skipped] = field(default_factory=list)
    recorded: dict[int, RecordedRun] = field(default_factory=dict)

    def skip(self, figure: str, reason: str) -> None:
        """Record a skipped panel once."""
        entry = Skipped(figure, reason)
        if entry not in self.skipped:
            self.skipped.append(entry)

    def robot_snapshots(self, log: LogData) -> list[Snapshot] | str:
        """Snapshots of ``log`` (computed once) or the reason they are unavailable."""
        key = id(log)
        if key not in self.snapshots:
            try:
                self.snapshots[key] = robot_snapshots(log, SNAPSHOTS)
            except SnapshotUnavailableError as exc:
                self.snapshots[key] = str(exc)
        return self.snapshots[key]
