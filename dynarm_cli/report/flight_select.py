"""Which flight logs give which flight figures (``base: floating`` logs; no plotting).

:func:`~dynarm_cli.report.select.plan_report` hands the flight logs of each (robot, task) group
here instead of giving them the fixed-base figures (whose snapshots and joint panels assume a
fixed root):

- every plan log → ``flight-motion`` (base and end effector) and ``flight-actuators`` (thrust
  vectors, gimbals, joint torques);
- the simulations of the primary controller (``whole_body`` when present, else the first log's),
  one per weight variant → the same two figures;
- simulations with at least two flight controllers (``whole_body`` and the ``multirotor``
  baseline) → ``flight-compare``, side by side, whole body first.

These figures are numbered ``Fig. F1``, ``Fig. F2``, … (:func:`~dynarm_cli.report.select.number_figures`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from dynarm_cli.report.flight_captions import FLIGHT_CAPTIONS
from dynarm_cli.report.flight_data import is_flight_log
from dynarm_cli.report.select import FigureSpec, LogInfo, PlannedFigure, Skipped

#: Flight controllers (``flight.controller``) in the order of the comparison figure.
FLIGHT_CONTROLLER_ORDER: tuple[str, ...] = ("whole_body", "multirotor")
#: Prefix of the flight figure kinds (their numbers: ``Fig. F<n>``).
FLIGHT_KIND_PREFIX = "flight-"

__all__ = ["FLIGHT_CONTROLLER_ORDER", "flight_controller", "is_flight", "plan_flight_group"]


def is_flight(info: LogInfo) -> bool:
    """True for the log of a ``base: floating`` plan or simulation (not a recorded robot run)."""
    return info.kind in ("plan", "sim") and is_flight_log(info.log)


def flight_controller(info: LogInfo) -> str:
    """``flight.controller`` of a flight simulation (``"whole_body"``, ``"multirotor"``); "" for
    a plan."""
    if info.kind != "sim":
        return ""
    return info.log.meta.settings.get("flight.controller", "") or "whole_body"


def _controller_key(name: str) -> tuple[int, str]:
    if name in FLIGHT_CONTROLLER_ORDER:
        return (FLIGHT_CONTROLLER_ORDER.index(name), "")
    return (len(FLIGHT_CONTROLLER_ORDER), name)


def _label(info: LogInfo) -> str:
    """``"#12 flight_swing (sim, whole_body, case C)"``."""
    parts = [info.kind]
    if flight_controller(info):
        parts.append(flight_controller(info))
    parts.append(info.short_variant)
    return f"#{info.index} {info.log.meta.scenario_name} ({', '.join(parts)})"


def _figure(key: str, kind: str, title: str, infos: Sequence[LogInfo]) -> PlannedFigure:
    notes = [f"{_label(i)} {i.incomplete_note}" for i in infos if i.incomplete_note]
    title = title if not notes else f"{title} [{'; '.join(notes)}]"
    return PlannedFigure(FigureSpec(key, title, FLIGHT_CAPTIONS[kind]), kind, tuple(infos))


def _per_log(keys: Callable[[str], str], info: LogInfo) -> list[PlannedFigure]:
    what = "Planned flight" if info.kind == "plan" else "Flight in simulation"
    label = _label(info)
    return [
        _figure(
            keys("flight-motion"),
            "flight-motion",
            f"{what}, base and end effector: {label}",
            [info],
        ),
        _figure(
            keys("flight-actuators"),
            "flight-actuators",
            f"{what}, thrust vectors, gimbals and joint torques: {label}",
            [info],
        ),
    ]


def plan_flight_group(
    infos: Sequence[LogInfo], keys: Callable[[str], str], skipped: list[Skipped]
) -> list[PlannedFigure]:
    """The flight figures of one (robot, task) group of flight logs (module docstring)."""
    del skipped  # every flight log gives its figures; what cannot be drawn is skipped later
    out: list[PlannedFigure] = []
    for plan in (i for i in infos if i.kind == "plan"):
        out.extend(_per_log(keys, plan))
    sims = [i for i in infos if i.kind == "sim"]
    if not sims:
        return out
    primary = min((flight_controller(s) for s in sims), key=_controller_key)
    seen: set[tuple[str, str, str]] = set()
    for info in sims:
        if flight_controller(info) == primary and info.variant not in seen:
            seen.add(info.variant)
            out.extend(_per_log(keys, info))
    first: dict[str, LogInfo] = {}
    for s in sims:
        first.setdefault(flight_controller(s), s)
    if len(first) >= 2:
        compared = [first[c] for c in sorted(first, key=_controller_key)]
        names = " vs ".join(flight_controller(c) for c in compared)
        logs = ", ".join(f"#{c.index}" for c in compared)
        title = (
            f"Flight controllers side by side ({names}): {compared[0].log.meta.scenario_name} "
            f"(logs {logs})"
        )
        out.append(_figure(keys("flight-compare"), "flight-compare", title, compared))
    return out
