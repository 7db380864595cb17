"""Sweep files: the YAML schema, the loader and its validation.

A sweep names a base scenario and the scenario keys to vary (by dotted path), and whether each
point is planned (``dynarm plan``) or simulated (``dynarm simulate``)::

    name: paper_weight_sweep          # [A-Za-z0-9_.-]+, default: the file stem
    base: ../fig5_case_C.yaml         # REQUIRED: scenario file, relative to this file
    mode: plan                        # plan | simulate
    combine: grid                     # grid (product of all axes) | zip (non-grid axes in step)
    seed: 0                           # integer >= 0, seeds the random axes
    set: {rate_hz: 200}               # dotted key -> value applied to every point (not varied)
    expect:                           # bounds on summary metrics, checked on every point
      tracking.ee_pos_error_max: {max: 0.01}
      rotors.*.steps_at_max: {max: 0}
    baseline:                         # tolerances of --baseline (default: exact)
      rtol: 0.0
      atol: 0.0
      tolerances: {"tracking.*": {rtol: 1.0e-6}}
    axes:                             # REQUIRED: dotted scenario key -> one axis
      id.weights.thrust: {logspace: {start: 0.01, stop: 10, num: 13}}
      planner.acceleration: {grid: [pinv, consistent]}
      task.speed: {values: [0.5, 1.0]}          # a bare list is the same as {values: [...]}
      sim.joint_pd.kp: {linspace: {start: 50, stop: 150, num: 3}}
      sim.thrust_noise: {random: {low: 0.0, high: 0.5, num: 4, log: false}}

Axis kinds:

- ``values: [v, …]`` — the listed values (any YAML data: numbers, strings, lists, mappings).
- ``grid: [v, …]`` — like ``values``, but always combined as a product with the other axes, also
  under ``combine: zip``.
- ``linspace: {start, stop, num}`` — ``num`` evenly spaced numbers, both ends included.
- ``logspace: {start, stop, num}`` — ``num`` geometrically spaced numbers from ``start`` to
  ``stop`` (the values themselves, not exponents; both > 0, both ends included).
- ``random: {low, high, num, log: false}`` — ``num`` uniform samples in ``[low, high)`` (log-uniform
  with ``log: true``, then ``low > 0``), from a generator seeded by ``seed`` and the key, so adding
  an axis does not change the samples of another.

``expect`` and ``baseline`` make the sweep a CI gate (``docs/sweeps.md``, "Gates in CI"): the
``expect`` keys are metrics of the summary schema (:mod:`dynarm_cli.metrics.catalog`; wildcards
in the joint or rotor name), merged over the base scenario's own ``expect`` (the sweep's entry
wins for the same key); ``baseline.tolerances`` keys are metric patterns (globs anywhere) whose
``rtol``/``atol`` replace the defaults for the metrics they match (the first matching entry wins).

Generated numbers are rounded to 12 significant digits, so ``0.1`` prints as ``0.1``.

Combination: with ``combine: grid`` the points are the Cartesian product of all axes, the first
axis varying slowest. With ``combine: zip`` the non-``grid`` axes advance together (they must have
the same length) and that block forms a product with every ``grid`` axis.

The file is read by the one config loader (:func:`dynarm_cli.config.read_yaml`: size bound,
duplicate keys rejected, YAML 1.2 numbers such as ``1e-3``). Every failure is a one-line
:class:`~dynarm_cli.sweep.errors.SweepError` ``<file>: <key>: <problem> (allowed: …)``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, Field, StrictInt, StrictStr, field_validator, model_validator

from dynarm_cli.config import describe_value as _got
from dynarm_cli.config import (
    dump_yaml,
    name_from_source,
    read_yaml,
    require_mapping,
    validate_model,
)
from dynarm_cli.config import fail as _fail
from dynarm_cli.metrics.catalog import (
    MetricPatternError,
    check_template,
    is_metric_pattern,
    templates_text,
)
from dynarm_cli.scenario.expect import Bound, check_expect_key
from dynarm_cli.scenario.values import NonNegativeReal
from dynarm_cli.sweep.axes import (
    AXIS_KINDS,
    SIGNIFICANT_DIGITS,
    AxisSpec,
    RandomSpec,
    RangeSpec,
    Strict,
    check_data,
)
from dynarm_cli.sweep.errors import SweepError

__all__ = [
    "AXIS_KINDS",
    "MAX_POINTS",
    "SIGNIFICANT_DIGITS",
    "AxisSpec",
    "BaselineSpec",
    "RandomSpec",
    "RangeSpec",
    "Sweep",
    "SweepSpec",
    "ToleranceSpec",
    "load_sweep",
    "parse_sweep",
]

#: Largest number of points one sweep may expand to (guards against a typo in ``num``).
MAX_POINTS = 100_000

_AXIS_HINT = "a list or a mapping with one of " + ", ".join(AXIS_KINDS)
_KEY_RE = re.compile(r"[A-Za-z0-9_]+(\.[A-Za-z0-9_]+)*")


def _check_key(key: object) -> str:
    """A dotted scenario key: identifiers or list indices joined by dots."""
    if not isinstance(key, str) or not _KEY_RE.fullmatch(key):
        raise _fail(
            f"axis key {_got(key)} is not a dotted scenario key (allowed: e.g. task.speed, "
            f"id.weights.thrust, task.start.2)"
        )
    if key == "expect" or key.startswith("expect."):
        raise _fail(
            f"key {key} is not varied or set per sweep (allowed: the sweep's own expect: block)"
        )
    return key


def _metric_key(key: str) -> str:
    """An ``expect`` key: a metric of the summary schema (joint and rotor names checked later)."""
    check_expect_key(key)
    try:
        check_template(key)
    except MetricPatternError as exc:
        raise _fail(str(exc)) from None
    return key


def _tolerance_key(key: str) -> str:
    """A ``baseline.tolerances`` key: a metric name or a glob matching some metric."""
    check_expect_key(key)
    if not is_metric_pattern(key):
        raise _fail(f"matches no metric (allowed: a glob over {templates_text()})")
    return key


class ToleranceSpec(Strict):
    """Tolerances of one metric pattern in a baseline comparison: ``|new - old| <= atol + rtol·|old|``."""

    rtol: NonNegativeReal | None = Field(default=None, description="number >= 0")
    atol: NonNegativeReal | None = Field(
        default=None, description="number >= 0, in the unit of the metric"
    )


class BaselineSpec(Strict):
    """The ``baseline:`` block: default tolerances and per-metric ones (``--rtol``/``--atol``
    replace the defaults)."""

    rtol: NonNegativeReal = Field(default=0.0, description="number >= 0")
    atol: NonNegativeReal = Field(default=0.0, description="number >= 0")
    tolerances: dict[
        Annotated[str, AfterValidator(_tolerance_key)],
        Annotated[ToleranceSpec, Field(description="mapping with rtol and/or atol")],
    ] = Field(default_factory=dict, description="mapping metric pattern -> {rtol, atol}")


class SweepSpec(Strict):
    """The keys of a sweep file (see the module docstring)."""

    name: StrictStr = Field(pattern=r"^[A-Za-z0-9_.-]+$", description="[A-Za-z0-9_.-]+")
    base: StrictStr = Field(
        min_length=1, description="path of the base scenario YAML, relative to the sweep file"
    )
    mode: Literal["plan", "simulate"] = Field(default="plan", description="plan, simulate")
    axes: dict[str, Annotated[AxisSpec, Field(description=_AXIS_HINT)]] = Field(
        min_length=1,
        description="mapping dotted scenario key -> axis (values, grid, logspace, linspace, "
        "random)",
    )
    combine: Literal["grid", "zip"] = Field(default="grid", description="grid, zip")
    seed: StrictInt = Field(default=0, ge=0, description="integer >= 0")
    overrides: dict[str, Any] = Field(
        default_factory=dict,
        alias="set",
        description="mapping dotted scenario key -> value applied to every point",
    )
    expect: dict[
        Annotated[str, AfterValidator(_metric_key)],
        Annotated[Bound, Field(description="mapping with min and/or max")],
    ] = Field(
        default_factory=dict,
        description="mapping summary metric -> {min, max} (docs/sweeps.md, Gates in CI)",
    )
    baseline: BaselineSpec = Field(
        default_factory=BaselineSpec, description="mapping with keys rtol, atol, tolerances"
    )

    @field_validator("axes", mode="before")
    @classmethod
    def _axis_keys(cls, value: object) -> object:
        """Check the axis keys before their axes."""
        if isinstance(value, Mapping):
            for key in value:
                _check_key(key)
        return value

    @field_validator("overrides", mode="before")
    @classmethod
    def _override_keys(cls, value: object) -> object:
        """Check ``set`` keys and values."""
        if isinstance(value, Mapping):
            for key, item in value.items():
                _check_key(key)
                check_data(item, str(key))
        return value

    @model_validator(mode="after")
    def _combinable(self) -> SweepSpec:
        """``zip`` needs equal lengths; the point count stays below :data:`MAX_POINTS`."""
        zipped = {k: a.size() for k, a in self.axes.items() if a.kind != "grid"}
        if self.combine == "zip" and len(set(zipped.values())) > 1:
            sizes = ", ".join(f"{k}: {n}" for k, n in zipped.items())
            raise _fail(
                f"combine: zip needs the non-grid axes to have the same number of values, "
                f"got {sizes} (allowed: equal lengths, or combine: grid)"
            )
        total = 1
        if self.combine == "zip" and zipped:
            total = next(iter(zipped.values()))
        for key, axis in self.axes.items():
            if self.combine == "grid" or axis.kind == "grid" or key not in zipped:
                total *= axis.size()
        if total > MAX_POINTS:
            raise _fail(f"axes: the axes give {total} points (allowed: at most {MAX_POINTS})")
        overlap = sorted(set(self.axes) & set(self.overrides))
        if overlap:
            raise _fail(
                f"set: key {overlap[0]} is both varied (axes) and fixed (set) "
                f"(allowed: each key in one of them)"
            )
        return self


@dataclass(frozen=True)
class Sweep:
    """A validated sweep file.

    Attributes:
        spec: the validated keys.
        source: the file as named in error messages.
        base_dir: absolute directory of the sweep file (``base`` is relative to it).
        base_path: absolute path of the base scenario file.
        text: the sweep file's text (copied into the output directory).
        sweep_hash: sha256 hex digest of the file bytes.
    """

    spec: SweepSpec
    source: str
    base_dir: Path
    base_path: Path
    text: str
    sweep_hash: str

    @property
    def name(self) -> str:
        """The sweep name (``name:`` or the file stem)."""
        return self.spec.name

    @property
    def mode(self) -> str:
        """``"plan"`` or ``"simulate"``."""
        return self.spec.mode


def parse_sweep(data: object, source: str, base_dir: Path, *, text: str = "") -> Sweep:
    """Validate an already-parsed sweep document.

    Args:
        data: the parsed YAML (a mapping).
        source: the file name used in error messages and for the default ``name``.
        base_dir: directory ``base`` is relative to.
        text: the file text (kept for provenance; defaults to a YAML dump of ``data``).

    Raises:
        SweepError: any invalid key or value, or the base scenario file is missing.
    """
    mapping = require_mapping(data, source, SweepSpec, error=SweepError)
    fields = dict(mapping)
    fields.setdefault("name", name_from_source(source, "sweep"))
    spec = validate_model(SweepSpec, fields, source, error=SweepError)
    base_dir = Path(base_dir).resolve()
    base_path = (base_dir / spec.base).resolve()
    if not base_path.is_file():
        raise SweepError(
            f"{source}: base: scenario file not found: {base_path} "
            f"(allowed: path of a scenario YAML relative to {base_dir})"
        )
    if not text:
        text = dump_yaml(dict(mapping))
    return Sweep(
        spec=spec,
        source=source,
        base_dir=base_dir,
        base_path=base_path,
        text=text,
        sweep_hash=hashlib.sha256(text.encode("utf-8")).hexdigest(),
    )


def load_sweep(path: Path) -> Sweep:
    """Read and validate a sweep YAML file (with :func:`dynarm_cli.config.read_yaml`).

    Raises:
        SweepError: missing, unreadable or too large file, invalid YAML, or invalid content.
    """
    doc = read_yaml(Path(path), kind="sweep", error=SweepError)
    sweep = parse_sweep(doc.data, doc.source, doc.path.resolve().parent, text=doc.text)
    return dataclasses.replace(sweep, sweep_hash=doc.sha256)
