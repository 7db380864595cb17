"""The in-memory form of an ingested run: every quantity resampled onto one time grid.

A :class:`Dataset` holds one row per grid time and, per quantity (see
:data:`~dynarm_cli.runs.quantities.QUANTITIES`), a ``(N, k)`` array over its element labels
(joint names, rotor names, ``x``/``y``/``z``, or one unnamed column for scalars), plus the raw
samples and the provenance: files, topics used, time source of each topic, alignment method and
everything that was skipped with the reason.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from dynarm_cli.runs.align import Series

if TYPE_CHECKING:
    from dynarm_cli.log.records import LogData, LogMeta

_NS = 1_000_000_000


@dataclass
class Quantity:
    """One quantity on the grid.

    Attributes:
        name: quantity name (``q_meas``, ``tau``, ``thrust``, ...).
        group: ``joints``, ``rotors``, ``xyz`` or ``scalar``.
        labels: element labels (joint / rotor names, ``x``/``y``/``z``; ``("",)`` for scalars).
        values: ``(N, len(labels))`` float64 values in SI units (NaN where undefined).
        unit: SI unit text.
        method: resampling method (``linear``, ``hold`` or ``exact`` for data already on the
            grid).
        topics: topics the values came from.
    """

    name: str
    group: str
    labels: tuple[str, ...]
    values: np.ndarray
    unit: str
    method: str
    topics: tuple[str, ...] = ()

    def columns(self) -> list[str]:
        """Column names: ``<name>.<label>``, or ``<name>`` for a scalar."""
        return [f"{self.name}.{label}" if label else self.name for label in self.labels]


@dataclass
class Skipped:
    """Something the ingest or the analysis left out, and why."""

    what: str
    reason: str

    def as_dict(self) -> dict[str, str]:
        """``{"what": ..., "reason": ...}``."""
        return {"what": self.what, "reason": self.reason}


@dataclass
class TopicUse:
    """How one bag topic was read.

    Attributes:
        topic: topic name.
        msgtype: message type (``pkg/msg/Name``).
        count: messages decoded.
        time_source: ``header`` (header stamps), ``receive`` (bag receive time) or
            ``header+receive`` (zero stamps replaced by the receive time).
        rate_hz: mean message rate over the topic's own span [Hz] (``None`` for < 2 messages).
        quantities: quantities filled from it.
        type_source: where the message definition came from (``bag``, ``store``, a ``.msg``
            path).
    """

    topic: str
    msgtype: str
    count: int
    time_source: str
    rate_hz: float | None
    quantities: tuple[str, ...]
    type_source: str = ""


@dataclass(frozen=True)
class LinkFrames:
    """The run's TF frames on the dataset grid (quantities ``link_pos`` and ``link_quat``).

    Attributes:
        names: frame names (the TF root's descendants, parents before children).
        parents: the parent frame of each (the TF root for its children).
        position: ``(N, L, 3)`` frame origins in the TF root frame [m] (NaN before a frame's
            first transform).
        orientation: ``(N, L, 4)`` unit quaternions ``[x, y, z, w]`` (renormalised after
            resampling).
    """

    names: tuple[str, ...]
    parents: tuple[str, ...]
    position: np.ndarray
    orientation: np.ndarray

    def index(self, name: str) -> int:
        """Column of frame ``name``."""
        return self.names.index(name)


@dataclass
class Dataset:
    """A run on one time grid (see the module docstring).

    Attributes:
        name: run name (stem of the first file).
        t: ``(N,)`` grid times [s] from :attr:`t0_ns`.
        t0_ns: absolute time of the first grid point [ns] (bag clock).
        quantities: quantity name → :class:`Quantity`.
        raw: column name → raw :class:`~dynarm_cli.runs.align.Series` (absolute ns times),
            for statistics that must not count resampled duplicates (e.g. solve times).
        joint_names: every joint label seen, in order of first appearance.
        rotor_names: every rotor label seen, in order of first appearance.
        files: input files.
        source_format: ``ros1``, ``ros2`` or ``dynarm``.
        topic_map: name and file of the topic map used (``""`` for a dynarm log).
        topics: bag topics read, by name.
        unmapped_topics: bag topics the map does not mention → message type.
        grid: how the grid was made (reference topic or rate).
        alignment: resampling methods used, one line per method.
        skipped: what was left out and why.
        log: the original log when the input was a dynarm MCAP log (on its own steps).
        log_meta: the metadata of a dynarm MCAP log, resampled (``--rate``) or not (``None``
            for bags): the robot, its base (``settings.base``) and limits the run was made with.
        scenario_yaml: the scenario text a dynarm log embeds (``""`` for bags).
        t_ns: absolute grid times [ns] (int64).
        tf_parents: TF frame → parent frame of the frames of ``link_pos`` (empty without TF).
    """

    name: str
    t: np.ndarray
    t0_ns: int
    quantities: dict[str, Quantity]
    raw: dict[str, Series] = field(default_factory=dict)
    joint_names: tuple[str, ...] = ()
    rotor_names: tuple[str, ...] = ()
    files: tuple[str, ...] = ()
    source_format: str = ""
    topic_map: str = ""
    topics: dict[str, TopicUse] = field(default_factory=dict)
    unmapped_topics: dict[str, str] = field(default_factory=dict)
    grid: str = ""
    alignment: dict[str, str] = field(default_factory=dict)
    skipped: list[Skipped] = field(default_factory=list)
    log: LogData | None = None
    log_meta: LogMeta | None = None
    t_ns: np.ndarray | None = None
    scenario_yaml: str = ""
    tf_parents: dict[str, str] = field(default_factory=dict)

    @property
    def grid_ns(self) -> np.ndarray:
        """Absolute grid times [ns] (int64)."""
        if self.t_ns is not None:
            return self.t_ns
        return self.t0_ns + np.round(self.t * _NS).astype(np.int64)

    def fresh(self, column: str) -> np.ndarray:
        """``(N,)`` mask of grid rows that coincide with a raw sample of ``column``."""
        series = self.raw.get(column)
        if series is None:
            return np.zeros(self.n_steps, dtype=bool)
        return np.isin(self.grid_ns, series.t_ns)

    def nearest(self, column: str) -> np.ndarray:
        """``(N,)`` value of the raw sample of ``column`` nearest to each grid time.

        NaN where the nearest sample is more than half the column's sampling period away. This
        pairs per-cycle values of a headerless topic (receive time = cycle time + latency) with
        their own cycle, where the zero-order hold of the grid would give the previous one.
        """
        series = self.raw.get(column)
        out = np.full(self.n_steps, np.nan)
        if series is None or series.size == 0:
            return out
        grid = self.grid_ns
        hi = np.clip(np.searchsorted(series.t_ns, grid), 0, series.size - 1)
        lo = np.clip(hi - 1, 0, series.size - 1)
        pick = np.where(np.abs(series.t_ns[lo] - grid) <= np.abs(series.t_ns[hi] - grid), lo, hi)
        dist = np.abs(series.t_ns[pick] - grid)
        half = 0.5 * series.period_ns() if series.size > 1 else 0.0
        ok = dist <= half
        out[ok] = series.values[pick[ok]]
        return out

    @property
    def n_steps(self) -> int:
        """Number of grid points ``N``."""
        return int(self.t.size)

    @property
    def duration(self) -> float:
        """Grid span [s]."""
        return float(self.t[-1] - self.t[0]) if self.t.size else 0.0

    def has(self, name: str) -> bool:
        """Whether quantity ``name`` is present with at least one finite value."""
        q = self.quantities.get(name)
        return q is not None and bool(np.any(np.isfinite(q.values)))

    def get(self, name: str, labels: tuple[str, ...] | list[str] | None = None) -> np.ndarray:
        """``(N, len(labels))`` values of ``name`` over ``labels`` (NaN for missing labels).

        Args:
            name: quantity name.
            labels: element labels (default: the quantity's own; for a missing quantity,
                ``None`` gives an ``(N, 0)`` array).
        """
        q = self.quantities.get(name)
        if labels is None:
            return q.values if q is not None else np.empty((self.n_steps, 0))
        out = np.full((self.n_steps, len(labels)), np.nan)
        if q is None:
            return out
        index = {label: i for i, label in enumerate(q.labels)}
        for j, label in enumerate(labels):
            if label in index:
                out[:, j] = q.values[:, index[label]]
        return out

    def link_frames(self) -> LinkFrames | None:
        """The TF frames of the run (``None`` when it has no ``/tf``)."""
        pos, quat = self.quantities.get("link_pos"), self.quantities.get("link_quat")
        if pos is None or quat is None or not pos.labels:
            return None
        names: list[str] = []
        for label in pos.labels:
            frame = label.rsplit(".", 1)[0]
            if frame not in names:
                names.append(frame)
        p = self.get("link_pos", [f"{n}.{a}" for n in names for a in "xyz"])
        q = self.get("link_quat", [f"{n}.{a}" for n in names for a in ("qx", "qy", "qz", "qw")])
        p = p.reshape(self.n_steps, len(names), 3)
        q = q.reshape(self.n_steps, len(names), 4)
        with np.errstate(invalid="ignore", divide="ignore"):
            q = q / np.linalg.norm(q, axis=-1, keepdims=True)
        parents = tuple(self.tf_parents.get(n, "") for n in names)
        return LinkFrames(tuple(names), parents, p, q)

    def dt(self) -> np.ndarray:
        """Time each grid row stands for [s]: the spacing to the next row (last: the median)."""
        if self.t.size < 2:
            return np.zeros(self.t.size)
        d = np.diff(self.t)
        return np.append(d, np.median(d))

    def columns(self) -> list[str]:
        """``t`` then every quantity's columns, in :data:`QUANTITIES` order."""
        out = ["t"]
        for q in self.ordered():
            out.extend(q.columns())
        return out

    def ordered(self) -> list[Quantity]:
        """Quantities in the canonical order of the quantity table."""
        from dynarm_cli.runs.quantities import QUANTITIES

        order = {name: i for i, name in enumerate(QUANTITIES)}
        return sorted(self.quantities.values(), key=lambda q: order.get(q.name, len(order)))

    def matrix(self) -> np.ndarray:
        """``(N, len(columns()))`` float64 values, ``t`` first."""
        blocks = [self.t.reshape(-1, 1)]
        blocks.extend(q.values.reshape(self.n_steps, -1) for q in self.ordered())
        return np.hstack(blocks) if blocks else np.empty((0, 0))

    def skip(self, what: str, reason: str) -> None:
        """Record that ``what`` was left out because of ``reason``."""
        if not any(s.what == what and s.reason == reason for s in self.skipped):
            self.skipped.append(Skipped(what, reason))

    def provenance(self) -> dict[str, Any]:
        """JSON-ready description of where the data came from and how it was aligned."""
        return {
            "name": self.name,
            "files": list(self.files),
            "format": self.source_format,
            "topic_map": self.topic_map,
            "t0_ns": int(self.t0_ns),
            "steps": self.n_steps,
            "duration": self.duration,
            "grid": self.grid,
            "alignment": dict(self.alignment),
            "topics": {
                name: {
                    "type": u.msgtype,
                    "count": u.count,
                    "time_source": u.time_source,
                    "rate_hz": u.rate_hz,
                    "quantities": list(u.quantities),
                    "type_source": u.type_source,
                }
                for name, u in sorted(self.topics.items())
            },
            "unmapped_topics": dict(sorted(self.unmapped_topics.items())),
            "quantities": {
                q.name: {
                    "labels": list(q.labels),
                    "unit": q.unit,
                    "method": q.method,
                    "topics": list(q.topics),
                }
                for q in self.ordered()
            },
        }
