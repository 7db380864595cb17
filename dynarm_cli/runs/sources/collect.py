"""Raw columns of a run (from any source) and their assembly onto one time grid.

Every adapter (:mod:`~dynarm_cli.runs.sources.bags`, :mod:`~dynarm_cli.runs.sources.dynarm`)
fills a :class:`Collected` with raw per-label series; :func:`assemble` resamples them onto one
grid (:mod:`dynarm_cli.runs.align`) into a :class:`~dynarm_cli.runs.dataset.Dataset`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from dynarm_cli.ingest.errors import BagReadError, MissingTopicsError
from dynarm_cli.runs.align import Series, describe_method, resample, uniform_grid
from dynarm_cli.runs.dataset import Dataset, Quantity, Skipped, TopicUse
from dynarm_cli.runs.quantities import QUANTITIES

_NS = 1_000_000_000
#: Most points a resampled run may have (``--rate``): 10 M rows of a few dozen columns is already
#: gigabytes; beyond it a typo (``--rate 1e9``) would exhaust the memory instead of failing.
MAX_GRID_POINTS = 10_000_000


@dataclass
class _Column:
    """Raw samples of one column with the topic they came from."""

    topic: str
    series: Series


@dataclass
class Collected:
    """Raw columns of a run before alignment.

    Attributes:
        columns: quantity → label → contributions (first one wins when several topics give
            the same column).
        methods: quantity → resampling method.
        stamps: topic → message times [ns] (for the grid).
        uses: topic → :class:`TopicUse`.
        demuxed: topics with one element per message.
        skipped: what was left out so far.
        tf_parents: TF frame → its parent frame, for the frames of ``link_pos``.
    """

    columns: dict[str, dict[str, list[_Column]]] = field(default_factory=dict)
    methods: dict[str, str] = field(default_factory=dict)
    stamps: dict[str, np.ndarray] = field(default_factory=dict)
    uses: dict[str, TopicUse] = field(default_factory=dict)
    demuxed: set[str] = field(default_factory=set)
    skipped: list[Skipped] = field(default_factory=list)
    tf_parents: dict[str, str] = field(default_factory=dict)

    def add(self, quantity: str, label: str, topic: str, series: Series, method: str) -> None:
        """Add one raw column."""
        self.methods.setdefault(quantity, method)
        self.columns.setdefault(quantity, {}).setdefault(label, []).append(_Column(topic, series))


def _choose_grid(
    collected: Collected, grid_topic: str | None, rate_hz: float | None
) -> tuple[np.ndarray, str]:
    """Grid times [ns] and their description."""
    stamps = {t: np.unique(s) for t, s in collected.stamps.items() if s.size}
    if not stamps:
        raise MissingTopicsError("no messages on any mapped topic: nothing to align")
    ref = grid_topic if grid_topic in stamps and stamps[grid_topic].size >= 2 else None
    why = "the topic map's grid_topic"
    if ref is None:

        def rate(topic: str) -> float:
            s = stamps[topic]
            return (s.size - 1) / ((s[-1] - s[0]) / _NS) if s.size > 1 and s[-1] > s[0] else 0.0

        header = [
            t
            for t in stamps
            if collected.uses[t].time_source.startswith("header") and t not in collected.demuxed
        ]
        pool = header or [t for t in stamps if t not in collected.demuxed] or list(stamps)
        ref = max(pool, key=lambda t: (rate(t), stamps[t].size))
        why = "the fastest header-stamped topic" if header else "the fastest topic"
    s = stamps[ref]
    if rate_hz is not None:
        span_s = (int(s[-1]) - int(s[0])) / _NS
        points = span_s * rate_hz + 1.0
        if points > MAX_GRID_POINTS:
            raise BagReadError(
                f"rate: {rate_hz:g} Hz over the {span_s:.3f} s of {ref} would be {points:.3g} "
                f"points; at most {MAX_GRID_POINTS} allowed (a rate <= "
                f"{(MAX_GRID_POINTS - 1) / max(span_s, 1e-9):.6g} Hz)"
            )
        grid = uniform_grid(int(s[0]), int(s[-1]), rate_hz)
        return grid, f"uniform {rate_hz:g} Hz over the span of {ref} ({why})"
    mean = (s.size - 1) / ((s[-1] - s[0]) / _NS) if s.size > 1 and s[-1] > s[0] else 0.0
    return s, f"stamps of {ref} ({why}; {s.size} points, {mean:.1f} Hz mean)"


def assemble(
    collected: Collected,
    *,
    name: str,
    files: Sequence[str],
    source_format: str,
    topic_map: str,
    grid_topic: str | None,
    rate_hz: float | None,
    rename: dict[str, str] | None = None,
    unmapped: dict[str, str] | None = None,
) -> Dataset:
    """Resample collected raw columns onto one grid and build the :class:`Dataset`.

    Raises:
        MissingTopicsError: nothing was collected.
    """
    rename = rename or {}
    skipped = list(collected.skipped)
    if not collected.columns:
        raise MissingTopicsError(
            f"{', '.join(files)}: no quantity could be read with topic map {topic_map}"
        )
    grid, grid_text = _choose_grid(collected, grid_topic, rate_hz)
    t0 = int(grid[0])
    quantities: dict[str, Quantity] = {}
    raw: dict[str, Series] = {}
    for qname in QUANTITIES:
        per_label = collected.columns.get(qname)
        if not per_label:
            continue
        spec = QUANTITIES[qname]
        method = collected.methods[qname]
        labels: list[str] = []
        blocks: list[np.ndarray] = []
        topics: list[str] = []
        for label, contributions in per_label.items():
            final = rename.get(label, label) if spec.group in ("joints", "rotors") else label
            if final in labels:
                skipped.append(
                    Skipped(f"{qname}.{final}", "given twice (after rename); first one kept")
                )
                continue
            first = contributions[0]
            for other in contributions[1:]:
                if other.topic != first.topic:
                    skipped.append(
                        Skipped(
                            f"{qname}.{final} from {other.topic}",
                            f"also given by {first.topic}, which is used",
                        )
                    )
            labels.append(final)
            blocks.append(resample(first.series, grid, method))
            column = f"{qname}.{final}" if final else qname
            raw[column] = first.series
            if first.topic not in topics:
                topics.append(first.topic)
        quantities[qname] = Quantity(
            name=qname,
            group=spec.group,
            labels=tuple(labels),
            values=np.column_stack(blocks) if blocks else np.empty((grid.size, 0)),
            unit=spec.unit,
            method=method,
            topics=tuple(topics),
        )
    joint_names: list[str] = []
    rotor_names: list[str] = []
    for q in quantities.values():
        target = (
            joint_names if q.group == "joints" else rotor_names if q.group == "rotors" else None
        )
        if target is not None:
            target.extend(label for label in q.labels if label not in target)
    methods = sorted({q.method for q in quantities.values()})
    alignment = {m: describe_method(m) for m in methods}
    alignment["time"] = (
        "header.stamp of each message; the bag's receive time for headerless messages and zero "
        "stamps; t = 0 at the first grid point"
    )
    return Dataset(
        name=name,
        t=(grid - t0) / _NS,
        t0_ns=t0,
        quantities=quantities,
        raw=raw,
        joint_names=tuple(joint_names),
        rotor_names=tuple(rotor_names),
        files=tuple(files),
        source_format=source_format,
        topic_map=topic_map,
        topics=dict(collected.uses),
        unmapped_topics=dict(unmapped or {}),
        grid=grid_text,
        alignment=alignment,
        skipped=skipped,
        t_ns=grid,
        tf_parents=dict(collected.tf_parents),
    )
