"""Sweep files: the YAML schema, the loader and its validation.

A sweep names a base scenario and the scenario keys to vary (by dotted path), and whether each
point is planned (``dynarm plan``) or simulated (``dynarm simulate``)::

    name: paper_weight_sweep          # [A-Za-z0-9_.-]+, default: the file stem
    base: ../fig5_case_C.yaml         # REQUIRED: scenario file, relative to this file
    mode: plan                        # plan | simulate
    combine: grid                     # grid (product of all axes) | zip (non-grid axes in step)
    seed: 0                           # integer >= 0, seeds the random axes
    set: {rate_hz: 200}               # dotted key -> value applied to every point (not varied)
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

Generated numbers are rounded to 12 significant digits, so ``0.1`` prints as ``0.1``.

Combination: with ``combine: grid`` the points are the Cartesian product of all axes, the first
axis varying slowest. With ``combine: zip`` the non-``grid`` axes advance together (they must have
the same length) and that block forms a product with every ``grid`` axis.

Every failure is a one-line :class:`~dynarm_cli.sweep.errors.SweepError`
``<file>: <key>: <problem> (allowed: …)``.
"""

from __future__ import annotations

import hashlib
import math
import re
import zlib
from collections.abc import Hashable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    StrictBool,
    StrictInt,
    StrictStr,
    ValidationError,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from dynarm_cli.scenario import describe_value, finite_float
from dynarm_cli.sweep.errors import SweepError

__all__ = [
    "AXIS_KINDS",
    "MAX_POINTS",
    "AxisSpec",
    "RandomSpec",
    "RangeSpec",
    "Sweep",
    "SweepSpec",
    "load_sweep",
    "parse_sweep",
]

#: The axis kinds of a sweep file, in the order they are documented.
AXIS_KINDS: tuple[str, ...] = ("values", "grid", "logspace", "linspace", "random")
#: Largest number of points one sweep may expand to (guards against a typo in ``num``).
MAX_POINTS = 100_000
#: Significant digits generated numbers (linspace, logspace, random) are rounded to.
SIGNIFICANT_DIGITS = 12

_NAME_RE = re.compile(r"[A-Za-z0-9_.-]+")
_KEY_RE = re.compile(r"[A-Za-z0-9_]+(\.[A-Za-z0-9_]+)*")


# One-line value descriptions and the finite-number check are the scenario loader's, so sweep
# files and scenario files report bad values the same way.
_got = describe_value
_finite = finite_float


def _fail(message: str) -> PydanticCustomError:
    """A pydantic error whose message is used verbatim (sweep-file error code)."""
    return PydanticCustomError("dynarm_sweep", "{message}", {"message": message})


def _check_data(value: object, where: str = "") -> None:
    """Require plain JSON-like data (so a value can be hashed, stored and put in the table)."""
    prefix = f"{where}: " if where else ""
    if value is None or isinstance(value, (bool, str, int)):
        return
    if isinstance(value, float):
        if not math.isfinite(value):
            raise _fail(f"{prefix}must be a finite number, got {_got(value)}")
        return
    if isinstance(value, list):
        for index, item in enumerate(value):
            _check_data(item, f"{where}[{index}]")
        return
    if isinstance(value, dict):
        for key, item in value.items():
            if not isinstance(key, str):
                raise _fail(f"{prefix}mapping keys must be strings, got {_got(key)}")
            _check_data(item, f"{where}.{key}" if where else key)
        return
    raise _fail(
        f"{prefix}must be a number, string, boolean, null, list or mapping, got {_got(value)}"
    )


def _round(value: float) -> float:
    """``value`` rounded to :data:`SIGNIFICANT_DIGITS` significant digits."""
    return float(f"{value:.{SIGNIFICANT_DIGITS}g}")


class _Strict(BaseModel):
    """Base of the sweep models: immutable, unknown keys rejected."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class RangeSpec(_Strict):
    """``{start, stop, num}`` of a ``linspace`` or ``logspace`` axis."""

    start: float = Field(description="number")
    stop: float = Field(description="number")
    num: StrictInt = Field(ge=1, description="integer >= 1")

    @field_validator("start", "stop", mode="before")
    @classmethod
    def _number(cls, value: object) -> float:
        """Strict finite number."""
        return _finite(value)


class RandomSpec(_Strict):
    """``{low, high, num, log}`` of a ``random`` axis."""

    low: float = Field(description="number")
    high: float = Field(description="number > low")
    num: StrictInt = Field(ge=1, description="integer >= 1")
    log: StrictBool = Field(default=False, description="true (log-uniform, low > 0) or false")

    @field_validator("low", "high", mode="before")
    @classmethod
    def _number(cls, value: object) -> float:
        """Strict finite number."""
        return _finite(value)

    @model_validator(mode="after")
    def _ordered(self) -> RandomSpec:
        """``low < high``; ``low > 0`` for log-uniform samples."""
        if not self.high > self.low:
            raise _fail(f"high must be > low, got low {self.low!r}, high {self.high!r}")
        if self.log and self.low <= 0:
            raise _fail(f"low must be > 0 with log: true, got {self.low!r}")
        return self


class AxisSpec(_Strict):
    """One axis: exactly one of ``values``, ``grid``, ``logspace``, ``linspace``, ``random``."""

    values: list[Any] | None = Field(default=None, description="non-empty list of values")
    grid: list[Any] | None = Field(default=None, description="non-empty list of values")
    logspace: RangeSpec | None = Field(
        default=None, description="mapping with start > 0, stop > 0, num >= 1"
    )
    linspace: RangeSpec | None = Field(
        default=None, description="mapping with start, stop, num >= 1"
    )
    random: RandomSpec | None = Field(
        default=None, description="mapping with low, high, num >= 1, log"
    )

    @model_validator(mode="before")
    @classmethod
    def _one_kind(cls, data: object) -> object:
        """Accept a bare list as ``values``; require exactly one axis kind."""
        if isinstance(data, list):
            return {"values": data}
        if not isinstance(data, Mapping):
            raise _fail(
                f"must be a list or a mapping with one of {', '.join(AXIS_KINDS)}, got {_got(data)}"
            )
        kinds = [k for k in data if k in AXIS_KINDS]
        if len(kinds) > 1:
            raise _fail(f"has {len(kinds)} axis kinds ({', '.join(kinds)}), give exactly one")
        if not kinds and not [k for k in data if k not in AXIS_KINDS]:
            raise _fail(f"is empty (allowed: one of {', '.join(AXIS_KINDS)})")
        return data

    @field_validator("values", "grid")
    @classmethod
    def _listed(cls, value: list[Any] | None) -> list[Any] | None:
        """Non-empty list of plain data."""
        if value is None:
            return None
        if not value:
            raise _fail("must not be an empty list")
        for index, item in enumerate(value):
            _check_data(item, f"[{index}]")
        return value

    @field_validator("logspace")
    @classmethod
    def _positive(cls, value: RangeSpec | None) -> RangeSpec | None:
        """Both ends of a geometric range are > 0."""
        if value is not None and (value.start <= 0 or value.stop <= 0):
            raise _fail(
                f"start and stop must be > 0, got start {value.start!r}, stop {value.stop!r}"
            )
        return value

    @model_validator(mode="after")
    def _has_kind(self) -> AxisSpec:
        """Exactly one kind is set (unknown keys are reported by ``extra="forbid"``)."""
        if sum(getattr(self, k) is not None for k in AXIS_KINDS) != 1:
            raise _fail(f"give exactly one of {', '.join(AXIS_KINDS)}")
        return self

    @property
    def kind(self) -> str:
        """The axis kind (one of :data:`AXIS_KINDS`)."""
        return next(k for k in AXIS_KINDS if getattr(self, k) is not None)

    def size(self) -> int:
        """Number of values of the axis."""
        if self.values is not None:
            return len(self.values)
        if self.grid is not None:
            return len(self.grid)
        spec = self.logspace or self.linspace or self.random
        assert spec is not None
        return spec.num

    def expand(self, key: str, seed: int) -> list[Any]:
        """The axis values, in order (see the module docstring for each kind).

        Args:
            key: the axis' dotted key (seeds a ``random`` axis together with ``seed``).
            seed: the sweep's ``seed``.
        """
        import numpy as np

        if self.values is not None:
            return list(self.values)
        if self.grid is not None:
            return list(self.grid)
        if self.linspace is not None:
            r = self.linspace
            return [_round(float(v)) for v in np.linspace(r.start, r.stop, r.num)]
        if self.logspace is not None:
            r = self.logspace
            return [_round(float(v)) for v in np.geomspace(r.start, r.stop, r.num)]
        assert self.random is not None
        rs = self.random
        rng = np.random.default_rng([seed, zlib.crc32(key.encode("utf-8"))])
        if rs.log:
            samples = 10.0 ** rng.uniform(math.log10(rs.low), math.log10(rs.high), rs.num)
        else:
            samples = rng.uniform(rs.low, rs.high, rs.num)
        return [_round(float(v)) for v in samples]


def _check_key(key: object) -> str:
    """A dotted scenario key: identifiers or list indices joined by dots."""
    if not isinstance(key, str) or not _KEY_RE.fullmatch(key):
        raise _fail(
            f"axis key {_got(key)} is not a dotted scenario key (allowed: e.g. task.speed, "
            f"id.weights.thrust, task.start.2)"
        )
    return key


class SweepSpec(_Strict):
    """The keys of a sweep file (see the module docstring)."""

    name: StrictStr = Field(pattern=r"^[A-Za-z0-9_.-]+$", description="[A-Za-z0-9_.-]+")
    base: StrictStr = Field(
        min_length=1, description="path of the base scenario YAML, relative to the sweep file"
    )
    mode: Literal["plan", "simulate"] = Field(default="plan", description="plan, simulate")
    axes: dict[str, AxisSpec] = Field(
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
                _check_data(item, str(key))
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


# --------------------------------------------------------------------------------------------
# Error formatting
# --------------------------------------------------------------------------------------------

_MODELS_BY_FIELD: dict[tuple[type[BaseModel], str], type[BaseModel]] = {
    (SweepSpec, "axes"): AxisSpec,
    (AxisSpec, "logspace"): RangeSpec,
    (AxisSpec, "linspace"): RangeSpec,
    (AxisSpec, "random"): RandomSpec,
}


def _user_keys(model: type[BaseModel]) -> list[str]:
    """The YAML keys of ``model`` (aliases where set), in declaration order."""
    return [f.alias or name for name, f in model.model_fields.items()]


def _field(model: type[BaseModel], key: str) -> tuple[str, Any] | None:
    """The (attribute name, FieldInfo) of the YAML key ``key`` of ``model``."""
    for name, f in model.model_fields.items():
        if (f.alias or name) == key:
            return name, f
    return None


def _describe(error: Mapping[str, Any]) -> str:
    """One pydantic error as ``dotted.key: problem (allowed: …)``."""
    loc = tuple(error.get("loc", ()))
    model: type[BaseModel] | None = SweepSpec
    parent: type[BaseModel] | None = SweepSpec
    hint: str | None = None
    parts: list[str] = []
    expect_axis_key = False
    for element in loc:
        text = str(element)
        if isinstance(element, int):
            parts.append(f"[{element}]")
            continue
        parts.append(text)
        if expect_axis_key:
            expect_axis_key = False
            model = AxisSpec
            parent = AxisSpec
            hint = "a list or a mapping with one of " + ", ".join(AXIS_KINDS)
            continue
        if model is None:
            continue
        parent = model
        found = _field(model, text)
        if found is None:
            model = None
            continue
        name, info = found
        hint = info.description
        nested = _MODELS_BY_FIELD.get((model, name))
        expect_axis_key = model is SweepSpec and name == "axes"
        model = None if expect_axis_key else nested
    path = ""
    for part in parts:
        path += part if part.startswith("[") or not path else "." + part
    path = path or "(top level)"
    kind = error.get("type", "")
    value = error.get("input")
    ctx: Mapping[str, Any] = error.get("ctx") or {}
    if kind == "extra_forbidden":
        allowed = ", ".join(_user_keys(parent)) if parent is not None else ""
        return f"{path}: unknown key" + (f" (allowed: {allowed})" if allowed else "")
    if kind == "dynarm_sweep":
        message = str(error.get("msg", ""))
    elif kind == "missing":
        message = "required key is missing"
    elif kind == "literal_error":
        expected = str(ctx.get("expected", "")).replace("'", "").replace(" or ", ", ")
        shown = repr(value) if isinstance(value, str) else _got(value)
        return f"{path}: invalid value {shown} (allowed: {expected})"
    elif kind in ("greater_than_equal", "greater_than"):
        symbol = ">=" if kind == "greater_than_equal" else ">"
        bound = ctx.get("ge", ctx.get("gt"))
        message = f"must be {symbol} {bound}, got {_got(value)}"
    elif kind in ("int_type", "int_from_float", "int_parsing"):
        message = f"must be an integer, got {_got(value)}"
    elif kind in ("bool_type", "bool_parsing"):
        message = f"must be true or false, got {_got(value)}"
    elif kind == "string_type":
        message = f"must be a string, got {_got(value)}"
    elif kind == "string_pattern_mismatch":
        message = f"invalid characters in {_got(value)}"
    elif kind == "string_too_short":
        message = "must not be empty"
    elif kind in ("dict_type", "model_type", "model_attributes_type"):
        message = f"must be a mapping, got {_got(value)}"
    elif kind == "list_type":
        message = f"must be a list, got {_got(value)}"
    elif kind == "too_short":
        message = "must not be empty"
    else:
        message = str(error.get("msg", kind))
    if hint and "(allowed:" not in message:
        message += f" (allowed: {hint})"
    if path == "(top level)" and kind == "dynarm_sweep":
        return message  # checks across keys name their key themselves
    return f"{path}: {message}"


def _one_line(text: str) -> str:
    """Collapse line breaks."""
    return " ".join(text.splitlines())


def _format_error(source: str, exc: ValidationError) -> str:
    """One line for a pydantic ``ValidationError`` (up to three errors, then a count)."""
    described: list[str] = []
    errors = exc.errors(include_url=False)
    # An unknown key is usually the cause of a "missing" one (a typo): report it first.
    errors.sort(key=lambda e: e.get("type") != "extra_forbidden")
    for error in errors:
        text = _describe(error)
        if text not in described:
            described.append(text)
    shown = described[:3]
    more = len(described) - len(shown)
    return _one_line(f"{source}: " + "; ".join(shown) + (f"; … and {more} more" if more else ""))


# --------------------------------------------------------------------------------------------
# Loading
# --------------------------------------------------------------------------------------------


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


class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that rejects a key given twice in one mapping."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Hashable, Any]:
        """Construct a mapping after checking its keys are unique."""
        seen: set[object] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if isinstance(key, Hashable) and key in seen:
                raise yaml.constructor.ConstructorError(
                    "while constructing a mapping",
                    node.start_mark,
                    f"found duplicate key {key!r}",
                    key_node.start_mark,
                )
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


def _default_name(source: str) -> str:
    """Sweep name from the file stem, restricted to ``[A-Za-z0-9_.-]``."""
    cleaned = re.sub(r"[^A-Za-z0-9_.-]", "_", Path(source).stem) if source else ""
    return cleaned or "sweep"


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
    if not isinstance(data, Mapping):
        what = "file is empty" if data is None else f"top level must be a mapping, got {_got(data)}"
        raise SweepError(f"{source}: {what} (allowed: keys {', '.join(_user_keys(SweepSpec))})")
    fields = dict(data)
    fields.setdefault("name", _default_name(source))
    try:
        spec = SweepSpec.model_validate(fields)
    except ValidationError as exc:
        raise SweepError(_format_error(source, exc)) from None
    base_dir = Path(base_dir).resolve()
    base_path = (base_dir / spec.base).resolve()
    if not base_path.is_file():
        raise SweepError(
            f"{source}: base: scenario file not found: {base_path} "
            f"(allowed: path of a scenario YAML relative to {base_dir})"
        )
    if not text:
        text = yaml.safe_dump(dict(data), sort_keys=False)
    return Sweep(
        spec=spec,
        source=source,
        base_dir=base_dir,
        base_path=base_path,
        text=text,
        sweep_hash=hashlib.sha256(text.encode("utf-8")).hexdigest(),
    )


def load_sweep(path: Path) -> Sweep:
    """Read and validate a sweep YAML file.

    Raises:
        SweepError: missing or unreadable file, invalid YAML, or invalid content.
    """
    path = Path(path)
    source = str(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise SweepError(f"{source}: file not found (allowed: path to a sweep YAML file)") from None
    except IsADirectoryError:
        raise SweepError(f"{source}: is a directory (allowed: path to a sweep YAML file)") from None
    except OSError as exc:
        raise SweepError(f"{source}: cannot read file: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise SweepError(f"{source}: not UTF-8 text (invalid byte at offset {exc.start})") from None
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)  # a SafeLoader subclass: safe
    except (yaml.YAMLError, ValueError, TypeError, RecursionError) as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f", line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or type(exc).__name__
        raise SweepError(_one_line(f"{source}: not valid YAML: {problem}{where}")) from None
    sweep = parse_sweep(data, source, path.resolve().parent, text=text)
    return Sweep(
        spec=sweep.spec,
        source=sweep.source,
        base_dir=sweep.base_dir,
        base_path=sweep.base_path,
        text=text,
        sweep_hash=hashlib.sha256(raw).hexdigest(),
    )
