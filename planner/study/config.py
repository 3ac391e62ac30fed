"""The experiment config: the file format as pydantic models, and the study it resolves to.

A config file is JSON (``assets/experiments/paper.json``; its JSON schema, for editors, is
``assets/experiments/schema.json``, written by ``motion-transfer experiment schema``). Every
key is checked on load and an error names the first bad one as a dotted path
(``passive.ab_m.thin``, ``n_values[0]``).

Factors. A study runs every *demonstration* × *variant* × group × instance; a variant is one
combination of the lip rule, re-routing and candidate-search factors (their product), and
every configured method plans every instance of every variant, head to head. A config that
gives none of the newer factor keys (``demonstrations``, ``lip_rules``, ``candidate_search``)
is the paper's study as before: lip rule ``paper``, no candidate search, one demonstration —
and keeps the hash it had, so results written before stay resumable.

Task. ``task`` (default ``pour``) is the task kind the study plans. A scoop study
(``"task": "scoop"``) holds sampled *tools* instead of sampled primaries: its columns are the
``tools`` of the config (e.g. spoon, ladle, cup, each with its sampling ranges) where a pour
study's are the primary's size categories; a pour config gives neither ``task`` nor ``tools``
and keeps its hash.

Hash. :func:`config_hash` covers what decides the results: the config without its free text
(``name``, ``description``) and with each demonstration by its content, not its location.
"""

from __future__ import annotations

import contextlib
import glob
import hashlib
import json
import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal, NamedTuple

import numpy as np
from pydantic import (
    AfterValidator,
    AllowInfNan,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    Strict,
    StrictBool,
    ValidationError,
    WithJsonSchema,
    model_validator,
)

from planner.cframes import LipRule
from planner.containers import MAX_EXPONENT, MAX_SIZE_M, MIN_EXPONENT, MIN_SIZE_M, Container
from planner.errors import ContainerError
from planner.study.errors import ExperimentConfigError
from planner.study.protocol import CATEGORIES
from planner.tasks import TaskKind
from planner.tools import MAX_HANDLE_M, MAX_HANDLE_WIDTH_M, MIN_HANDLE_WIDTH_M, Tool, ToolShape
from planner.transfer import MAX_PASSIVE_DISTANCE_M, Method

__all__ = [
    "REPO_ROOT",
    "WALL_THICKNESS_M",
    "ContainerSampling",
    "DemonstrationSource",
    "ExperimentConfig",
    "HeightRanges",
    "InstanceKey",
    "Interval",
    "Study",
    "TableArea",
    "ToolSampling",
    "Variant",
    "WidthRanges",
    "config_hash",
    "config_json_schema",
    "config_to_dict",
    "demonstration_digest",
    "hashed_view",
    "load_study",
    "parse_config",
    "study_from_dict",
]

REPO_ROOT = Path(__file__).resolve().parents[2]
WALL_THICKNESS_M = 0.003  # of every sampled container (Container's default)
DEFAULT_LIP_RULES: tuple[str, ...] = (LipRule.PAPER.value,)

# --------------------------------------------------------------------------- scalar types

Number = Annotated[float, Strict(), AllowInfNan(False)]  # "40" or true are no numbers
Integer = Annotated[int, Strict()]


def _non_empty(value: str) -> str:
    if not value.strip():
        raise ValueError("must be a non-empty string")
    return value


Text = Annotated[str, Strict(), AfterValidator(_non_empty)]


class _AtKeyError(ValueError):
    """A validation error that belongs to a sub-key of where it is raised (``ab_m.thin``)."""

    def __init__(self, key: str, problem: str) -> None:
        super().__init__(problem)
        self.key = key


class Interval(NamedTuple):
    """Uniform sampling range ``[low, high)``; a ``[low, high]`` pair in the file."""

    low: Number
    high: Number

    def sample(self, rng: np.random.Generator) -> float:
        return float(rng.uniform(self.low, self.high))


def _ordered(v: Interval) -> Interval:
    if not v.low < v.high:
        raise ValueError(f"low must be below high, got [{v.low}, {v.high}]")
    return v


def _within(low: float, high: float) -> AfterValidator:
    def check(v: Interval) -> Interval:
        for end, x in (("low", v.low), ("high", v.high)):
            if not low <= x <= high:
                raise ValueError(f"{end} must be in [{low}, {high}], got {x}")
        return v

    return AfterValidator(check)


# The wall must fit twice across a half-width.
SizeRange = Annotated[
    Interval, AfterValidator(_ordered), _within(max(2 * WALL_THICKNESS_M, MIN_SIZE_M), MAX_SIZE_M)
]
HeightRange = Annotated[Interval, AfterValidator(_ordered), _within(MIN_SIZE_M, MAX_SIZE_M)]
Range = Annotated[Interval, AfterValidator(_ordered)]


def _choices(allowed: Sequence[str]) -> AfterValidator:
    def check(values: tuple[str, ...]) -> tuple[str, ...]:
        if not values:
            raise ValueError(f"must be a non-empty list; choose from {', '.join(allowed)}")
        for item in values:
            if item not in allowed:
                raise ValueError(f"unknown value {item!r}; choose from {', '.join(allowed)}")
        if len(set(values)) != len(values):
            raise ValueError(f"has duplicates: {list(values)}")
        return values

    return AfterValidator(check)


def _one_or_list_of_bools(value: Any) -> Any:
    if isinstance(value, bool):
        return (value,)
    if isinstance(value, list | tuple) and value and all(isinstance(v, bool) for v in value):
        if len(set(value)) != len(value):
            raise ValueError(f"has duplicates: {list(value)}")
        return tuple(value)
    raise ValueError(f"must be true, false or a list of both, got {value!r}")


BoolFactor = Annotated[
    tuple[StrictBool, ...],
    BeforeValidator(_one_or_list_of_bools),
    WithJsonSchema(
        {
            "anyOf": [
                {"type": "boolean"},
                {"type": "array", "items": {"type": "boolean"}, "minItems": 1, "uniqueItems": True},
            ]
        }
    ),
]
Methods = Annotated[tuple[str, ...], _choices([m.value for m in Method])]
LipRules = Annotated[tuple[str, ...], _choices([r.value for r in LipRule])]
Categories = Annotated[tuple[str, ...], _choices(CATEGORIES)]


def _distinct(values: tuple[float, ...]) -> tuple[float, ...]:
    if len(set(values)) != len(values):
        raise ValueError(f"has duplicates: {list(values)}")
    return values


# -------------------------------------------------------------------------------- models


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class WidthRanges(_Model):
    """Half-width ranges (a and b, drawn independently) of the two width categories [m]."""

    thin: SizeRange = Field(description="[low, high) of a and b of thin containers [m]")
    fat: SizeRange = Field(description="[low, high) of a and b of fat containers [m]")


class HeightRanges(_Model):
    """Height ranges of the two height categories [m]."""

    short: HeightRange = Field(description="[low, high) of h of short containers [m]")
    tall: HeightRange = Field(description="[low, high) of h of tall containers [m]")


class ContainerSampling(_Model):
    """Category thresholds and sampling ranges of one role (primary or passive) [m].

    Thin means both a and b below ``thin_below_m``; short means h below ``short_below_m``.
    Thin ranges lie below the threshold, fat ranges at or above it (checked on load), so a
    sampled container always belongs to the category it was drawn for.
    """

    thin_below_m: Number = Field(gt=0.0, description="thin if a and b are below this [m]")
    short_below_m: Number = Field(gt=0.0, description="short if h is below this [m]")
    ab_m: WidthRanges
    h_m: HeightRanges

    @model_validator(mode="after")
    def _ranges_match_thresholds(self) -> ContainerSampling:
        thin, short = self.thin_below_m, self.short_below_m
        if self.ab_m.thin.high > thin:
            raise _AtKeyError("ab_m.thin", f"must lie below thin_below_m = {thin} m")
        if self.ab_m.fat.low < thin:
            raise _AtKeyError("ab_m.fat", f"must start at or above thin_below_m = {thin} m")
        if self.h_m.short.high > short:
            raise _AtKeyError("h_m.short", f"must lie below short_below_m = {short} m")
        if self.h_m.tall.low < short:
            raise _AtKeyError("h_m.tall", f"must start at or above short_below_m = {short} m")
        return self

    def category(self, a: float, b: float, h: float) -> str:
        width = "thin" if a < self.thin_below_m and b < self.thin_below_m else "fat"
        height = "short" if h < self.short_below_m else "tall"
        return f"{width}_{height}"

    def sample(self, category: str, n: float, rng: np.random.Generator) -> Container:
        """Draw a, b (independently) and h of ``category`` for exponent ``n``."""
        width, height = category.split("_")
        ab = self.ab_m.thin if width == "thin" else self.ab_m.fat
        hr = self.h_m.short if height == "short" else self.h_m.tall
        a, b, h = ab.sample(rng), ab.sample(rng), hr.sample(rng)
        # uniform(low, high) may round up to high; keep thin / short strictly below.
        if width == "thin":
            a, b = (min(v, math.nextafter(self.thin_below_m, 0.0)) for v in (a, b))
        if height == "short":
            h = min(h, math.nextafter(self.short_below_m, 0.0))
        return Container(a, b, n, h, wall_m=WALL_THICKNESS_M)


class ToolSampling(_Model):
    """Sampling ranges of one scooping tool of a scoop study (a column of its tables) [m].

    The bowl's half-widths a and b are drawn independently, its depth h and the handle's
    length uniformly; the bowl's exponent and the handle's width are fixed. A cup has no
    handle. How the drawn tool is held: :func:`planner.study.sampling.held_like`.
    """

    shape: Literal["spoon", "cup"] = Field(
        description="spoon: a bowl on a handle (a spoon or ladle); cup: a container as a scoop"
    )
    bowl_ab_m: SizeRange = Field(description="[low, high) of the bowl's a and b [m]")
    bowl_h_m: HeightRange = Field(description="[low, high) of the bowl's depth h [m]")
    bowl_n: Annotated[Number, Field(ge=MIN_EXPONENT, le=MAX_EXPONENT)] = Field(
        2.0, description="the bowl's super-ellipse exponent"
    )
    bowl_wall_m: Annotated[Number, Field(gt=0.0, le=0.01)] = Field(
        WALL_THICKNESS_M, description="the bowl's wall thickness [m]"
    )
    handle_length_m: Annotated[Range, _within(0.0, MAX_HANDLE_M)] | None = Field(
        None, description="[low, high) of the handle from the bowl's back rim (spoons only) [m]"
    )
    handle_width_m: Annotated[Number, Field(ge=MIN_HANDLE_WIDTH_M, le=MAX_HANDLE_WIDTH_M)] = Field(
        0.01, description="side of the handle's square section [m]"
    )
    source: str = Field("", description="where the ranges come from, for the report")

    @model_validator(mode="after")
    def _handle_matches_shape(self) -> ToolSampling:
        if self.shape == "spoon" and self.handle_length_m is None:
            raise _AtKeyError("handle_length_m", "missing: a spoon has a handle")
        if self.shape == "cup" and self.handle_length_m is not None:
            raise _AtKeyError("handle_length_m", "a cup has no handle; leave it out")
        for a in (self.bowl_ab_m.low, self.bowl_ab_m.high):
            for h in (self.bowl_h_m.low, self.bowl_h_m.high):
                try:
                    Container(a, a, self.bowl_n, h, wall_m=self.bowl_wall_m)
                except ContainerError as exc:
                    raise _AtKeyError("bowl_ab_m", f"range gives an invalid bowl: {exc}") from None
        return self

    def sample(self, rng: np.random.Generator) -> Tool:
        """Draw a tool (held with its default grip; the study holds it as the
        demonstration holds its own)."""
        a, b, h = self.bowl_ab_m.sample(rng), self.bowl_ab_m.sample(rng), self.bowl_h_m.sample(rng)
        bowl = Container(a, b, self.bowl_n, h, wall_m=self.bowl_wall_m)
        handle = self.handle_length_m.sample(rng) if self.handle_length_m is not None else 0.0
        return Tool(ToolShape(self.shape), bowl, handle, self.handle_width_m)


class TableArea(_Model):
    """Where the passive's base may stand: x, y [m] and yaw [deg], each uniform."""

    x_m: Range = Field(description="[low, high) of the passive's x in the base frame [m]")
    y_m: Range = Field(description="[low, high) of the passive's y in the base frame [m]")
    yaw_deg: Annotated[Range, _within(-360.0, 360.0)] = Field(
        description="[low, high) of the passive's yaw about +z [deg]"
    )

    @model_validator(mode="after")
    def _within_reach(self) -> TableArea:
        reach = max(math.hypot(x, y) for x in self.x_m for y in self.y_m)
        if reach > MAX_PASSIVE_DISTANCE_M:
            raise ValueError(
                f"reaches {reach:.3f} m from the base, beyond {MAX_PASSIVE_DISTANCE_M} m"
            )
        return self


class Variant(NamedTuple):
    """One combination of the planner factors; every method plans every instance of it."""

    lip_rule: str
    reroute: bool
    candidate_search: bool

    @property
    def label(self) -> str:
        """``paper``, ``demonstration+reroute+search``, … (the results' ``variant`` column)."""
        flags = ("+reroute" if self.reroute else "") + ("+search" if self.candidate_search else "")
        return self.lip_rule + flags

    @classmethod
    def from_label(cls, label: str) -> Variant:
        rule, *flags = label.split("+")
        return cls(LipRule(rule).value, "reroute" in flags, "search" in flags)


class ExperimentConfig(_Model):
    """The experiment config file (see the module docstring and the README's study section)."""

    schema_ref: str | None = Field(
        None, alias="$schema", description="JSON schema for editors; ignored by the study"
    )
    name: Text = Field(description="short name of the study")
    task: Literal["pour", "scoop"] = Field(
        "pour", description="the task kind planned (planner.tasks.TaskKind); default pour"
    )
    description: str = Field("", description="free text, not part of the hash")
    demonstration: Text | None = Field(
        None, description="one demonstration folder (relative to the config, then the repo)"
    )
    demonstrations: tuple[Text, ...] | None = Field(
        None,
        min_length=1,
        description="demonstration folders or glob patterns; each row names its demonstration",
    )
    seed: Integer = Field(ge=0, description="root seed of every instance's generator")
    methods: Methods = Field(description="transfer methods, compared on the same instances")
    lip_rules: LipRules = Field(
        DEFAULT_LIP_RULES, description="factor: lip rules of the new primary (cframes.LipRule)"
    )
    reroute_first_approach: BoolFactor = Field(
        False,
        validate_default=True,
        description="factor: let the planner re-route the approach to the first guiding pose",
    )
    candidate_search: BoolFactor = Field(
        False,
        validate_default=True,
        description="factor: try other lips and lifts when the first plan fails a check",
    )
    tilt_threshold_deg: Number = Field(
        gt=0.0, le=180.0, description="pouring starts at this tilt from vertical [deg]"
    )
    n_values: Annotated[
        tuple[Annotated[Number, Field(ge=MIN_EXPONENT, le=MAX_EXPONENT)], ...],
        AfterValidator(_distinct),
    ] = Field(min_length=1, description="super-ellipse exponents, instances_per_n each")
    instances_per_n: Integer = Field(ge=1, description="instances per n value and group")
    n_pairing: Literal["same", "independent"] = Field(
        description="same: passive shares the primary's n; independent: drawn from n_values"
    )
    max_attempts: Integer = Field(ge=1, description="draws per instance before giving up")
    roi_factor: Annotated[Number, Field(ge=1.0)] | None = Field(
        None, description="keep guiding poses within this factor of the closest approach"
    )
    primary: ContainerSampling | None = Field(
        None, description="held container categories and ranges (pour studies)"
    )
    tools: dict[Text, ToolSampling] | None = Field(
        None,
        min_length=1,
        description="scoop studies: the sampled tools by name, the columns of the study",
    )
    passive: ContainerSampling = Field(description="receiving container categories and ranges")
    table: TableArea
    passive_categories: Categories = Field(CATEGORIES, description="rows of the study")
    primary_categories: Categories = Field(
        CATEGORIES, description="columns of a pour study (a scoop study's are its tools)"
    )

    @model_validator(mode="after")
    def _check(self) -> ExperimentConfig:
        if self.demonstration is not None and self.demonstrations is not None:
            raise _AtKeyError(
                "demonstrations", "give 'demonstration' or 'demonstrations', not both"
            )
        if self.demonstration is None and self.demonstrations is None:
            raise _AtKeyError(
                "demonstration",
                "missing: give 'demonstration' (a folder) or 'demonstrations' (folders or globs)",
            )
        if self.task == TaskKind.POUR:
            if self.primary is None:
                raise _AtKeyError("primary", "missing: a pour study samples its primaries")
            if self.tools is not None:
                raise _AtKeyError("tools", "a pour holds a primary, not a tool; leave it out")
        else:
            if self.tools is None:
                raise _AtKeyError("tools", "missing: a scoop study samples its tools")
            for key in ("primary", "primary_categories"):
                if key in self.model_fields_set:
                    raise _AtKeyError(key, "a scoop holds a tool: its columns are 'tools'")
        # Fail at load time, not in a worker, if a range extreme is no valid container.
        for role in ("primary", "passive"):
            s: ContainerSampling | None = getattr(self, role)
            if s is None:
                continue
            for n in self.n_values:
                for a in (s.ab_m.thin.low, s.ab_m.fat.high):
                    for h in (s.h_m.short.low, s.h_m.tall.high):
                        try:
                            Container(a, a, n, h, wall_m=WALL_THICKNESS_M)
                        except ContainerError as exc:
                            raise _AtKeyError(
                                role, f"range gives an invalid container: {exc}"
                            ) from None
        return self

    @property
    def demonstration_patterns(self) -> tuple[str, ...]:
        return self.demonstrations or ((self.demonstration,) if self.demonstration else ())

    @property
    def variants(self) -> tuple[Variant, ...]:
        """The product of the factors, lip rule slowest."""
        return tuple(
            Variant(rule, reroute, search)
            for rule in self.lip_rules
            for reroute in self.reroute_first_approach
            for search in self.candidate_search
        )

    @property
    def instances_per_group(self) -> int:
        return len(self.n_values) * self.instances_per_n

    @property
    def kind(self) -> TaskKind:
        return TaskKind(self.task)

    @property
    def columns(self) -> tuple[str, ...]:
        """Every column the group numbers count: the primary's four categories (pour), the
        tools' names in config order (scoop)."""
        return CATEGORIES if self.tools is None else tuple(self.tools)

    @property
    def selected_columns(self) -> tuple[str, ...]:
        return self.primary_categories if self.tools is None else tuple(self.tools)

    @property
    def group_count(self) -> int:
        return len(CATEGORIES) * len(self.columns)

    def group_number(self, passive_category: str, column: str) -> int:
        """``passive index · columns + column index`` (a pour: the paper's 0–15)."""
        return len(self.columns) * CATEGORIES.index(passive_category) + self.columns.index(column)

    def categories_of(self, group: int) -> tuple[str, str]:
        """(passive category, column) of a group number."""
        return CATEGORIES[group // len(self.columns)], self.columns[group % len(self.columns)]

    @property
    def groups(self) -> tuple[tuple[int, str, str], ...]:
        """(group number, passive category, column) of every selected group; a column is
        a primary category (pour) or a tool (scoop)."""
        return tuple(
            (self.group_number(p, r), p, r)
            for p in self.passive_categories
            for r in self.selected_columns
        )

    def n_of(self, instance: int) -> float:
        return self.n_values[instance % len(self.n_values)]


def _key_of(loc: Sequence[int | str]) -> str:
    key = ""
    for part in loc:
        key += f"[{part}]" if isinstance(part, int) else (f".{part}" if key else str(part))
    return key


def _model_at(loc: Sequence[int | str]) -> type[BaseModel] | None:
    model: type[BaseModel] = ExperimentConfig
    for part in loc:
        if isinstance(part, int):
            return None
        info = model.model_fields.get(part) or next(
            (f for f in model.model_fields.values() if f.alias == part), None
        )
        annotation = info.annotation if info else None
        if not (isinstance(annotation, type) and issubclass(annotation, BaseModel)):
            return None
        model = annotation
    return model


def _error_from(source: str, exc: ValidationError) -> ExperimentConfigError:
    """The first pydantic error as one line naming the key."""
    err = exc.errors()[0]
    loc: list[int | str] = list(err["loc"])
    cause = (err.get("ctx") or {}).get("error")
    if isinstance(cause, _AtKeyError):
        loc += cause.key.split(".")
    kind = err["type"]
    if kind == "extra_forbidden":
        model = _model_at(loc[:-1])
        allowed = sorted(f.alias or k for k, f in model.model_fields.items()) if model else []
        problem = f"unknown key; allowed here: {', '.join(allowed)}"
    elif kind == "missing":
        problem = "missing"
    else:
        problem = str(err["msg"]).removeprefix("Value error, ")
        if kind != "value_error" and "input" in err:  # our own messages say it already
            problem += f", got {err['input']!r}"
    return ExperimentConfigError(source, _key_of(loc), problem)


def parse_config(obj: Any, source: str = "<dict>") -> ExperimentConfig:
    """Validate a decoded JSON config (no file-system access).

    Raises:
        ExperimentConfigError: Naming the first bad key.
    """
    if not isinstance(obj, Mapping):
        raise ExperimentConfigError(source, "(file)", f"must be a JSON object, got {obj!r}")
    try:
        return ExperimentConfig.model_validate(obj)
    except ValidationError as exc:
        raise _error_from(source, exc) from None


def config_to_dict(config: ExperimentConfig) -> dict[str, Any]:
    """The config as JSON-ready data in the file layout (single factor values as booleans)."""
    data = config.model_dump(mode="json", by_alias=True)
    for key in ("$schema", "demonstration", "demonstrations", "primary", "tools"):
        if data[key] is None:
            del data[key]
    if data["task"] == TaskKind.POUR.value:
        del data["task"]  # the default: a pour config reads as it was written
    else:
        del data["primary_categories"]
    for key in ("reroute_first_approach", "candidate_search"):
        if len(data[key]) == 1:
            data[key] = data[key][0]
    return data


def config_json_schema() -> dict[str, Any]:
    """JSON schema of the config file (draft 2020-12), for editors."""
    schema = ExperimentConfig.model_json_schema(by_alias=True)
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "motion-transfer experiment config"
    return schema


# ------------------------------------------------------------------------ resolved study


class InstanceKey(NamedTuple):
    """One unit of work: every attempt of one instance of one demonstration and variant."""

    demonstration: str
    variant: str
    group: int
    instance: int


@dataclass(frozen=True)
class DemonstrationSource:
    """A demonstration of the study.

    Attributes:
        name: Its folder's name, the ``demonstration`` column of the results.
        folder: The folder, absolute.
        sha256: :func:`demonstration_digest` of its content.
    """

    name: str
    folder: Path
    sha256: str


@dataclass(frozen=True)
class Study:
    """A validated config with its demonstrations found on disk.

    Attributes:
        config: The config.
        demonstrations: In config order (globs sorted by name).
        source: The config file it was read from (not part of equality or the hash).
    """

    config: ExperimentConfig
    demonstrations: tuple[DemonstrationSource, ...]
    source: Path | None = field(default=None, compare=False)

    @property
    def name(self) -> str:
        return self.config.name

    @property
    def variants(self) -> tuple[Variant, ...]:
        return self.config.variants

    def instance_keys(self) -> list[InstanceKey]:
        """Every unit, index-major so a partial run covers every group, demonstration and
        variant evenly."""
        return [
            InstanceKey(d.name, v.label, g, i)
            for i in range(self.config.instances_per_group)
            for d in self.demonstrations
            for v in self.variants
            for g, _, _ in self.config.groups
        ]

    @property
    def instance_count(self) -> int:
        c = self.config
        return len(c.groups) * c.instances_per_group * len(self.demonstrations) * len(c.variants)

    def with_changes(self, **changes: Any) -> Study:
        """A copy with config keys replaced, validated again."""
        data = {**config_to_dict(self.config), **changes}
        base = self.source.parent if self.source else None
        return study_from_dict(data, source=str(self.source or "<dict>"), base_dir=base)


def _looks_like_demo(folder: Path) -> bool:
    return (folder / "joint_angles.csv").is_file()


def _resolve(pattern: str, base_dir: Path | None, key: str, source: str) -> list[Path]:
    path = Path(pattern).expanduser()
    roots = (
        [Path()]
        if path.is_absolute()
        else [*([base_dir] if base_dir is not None else []), REPO_ROOT]
    )
    if glob.has_magic(pattern):
        for root in roots:
            found = sorted(
                Path(p).resolve()
                for p in glob.glob(str(root / path))
                if Path(p).is_dir() and _looks_like_demo(Path(p))
            )
            if found:
                return found
        where = ", ".join(str(r / path) for r in roots)
        raise ExperimentConfigError(
            source, key, f"pattern {pattern!r} matches no demonstration folder (tried: {where})"
        )
    candidates = [root / path for root in roots]
    for candidate in candidates:
        if candidate.is_dir():
            return [candidate.resolve()]
    tried = ", ".join(str(c) for c in candidates)
    raise ExperimentConfigError(
        source, key, f"no demonstration folder {pattern!r} (looked in: {tried})"
    )


def _demonstration_sources(
    config: ExperimentConfig, base_dir: Path | None, source: str
) -> tuple[DemonstrationSource, ...]:
    single = config.demonstrations is None
    folders: list[Path] = []
    for k, pattern in enumerate(config.demonstration_patterns):
        key = "demonstration" if single else f"demonstrations[{k}]"
        folders += [f for f in _resolve(pattern, base_dir, key, source) if f not in folders]
    names = [f.name for f in folders]
    clash = next((n for n in names if names.count(n) > 1), None)
    if clash is not None:
        paths = ", ".join(str(f) for f in folders if f.name == clash)
        raise ExperimentConfigError(
            source,
            "demonstrations",
            f"two folders are named {clash!r} ({paths}); rows name demonstrations by folder "
            "name, so rename one",
        )
    return tuple(DemonstrationSource(f.name, f, demonstration_digest(f)) for f in folders)


def study_from_dict(obj: Any, source: str = "<dict>", base_dir: str | Path | None = None) -> Study:
    """Validate a decoded JSON config and find its demonstrations.

    Args:
        obj: The decoded JSON object.
        source: Name used in error messages.
        base_dir: Folder relative demonstration paths and globs are tried against first
            (then the repository root).

    Raises:
        ExperimentConfigError: Naming the first bad key.
    """
    config = parse_config(obj, source)
    demos = _demonstration_sources(config, Path(base_dir) if base_dir else None, source)
    return Study(config, demos, Path(source) if source != "<dict>" else None)


def load_study(path: str | Path) -> Study:
    """Read and validate an experiment config JSON file.

    Raises:
        ExperimentConfigError: Unreadable file, bad JSON, or a bad key (named).
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ExperimentConfigError(str(p), "(file)", f"cannot read: {exc.strerror}") from None
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ExperimentConfigError(
            str(p), "(file)", f"invalid JSON at line {exc.lineno}: {exc.msg}"
        ) from None
    return study_from_dict(obj, source=str(p), base_dir=p.resolve().parent)


# ---------------------------------------------------------------------------------- hash


def demonstration_digest(folder: Path) -> str:
    """SHA-256 over a demonstration's content, so the hash follows content, not location.

    The recordings count byte for byte; ``task.json`` counts by its parsed content without
    its free-text ``description``.
    """
    digest = hashlib.sha256()
    for name in ("joint_angles.csv", "object_poses.csv", "task.json"):
        path = folder / name
        digest.update(name.encode())
        data = path.read_bytes() if path.exists() else b"<missing>"
        if name == "task.json" and path.exists():
            with contextlib.suppress(ValueError):
                task = json.loads(data)
                if isinstance(task, dict):
                    task.pop("description", None)
                data = json.dumps(task, sort_keys=True, separators=(",", ":")).encode()
        digest.update(data)
    return digest.hexdigest()


def hashed_view(study: Study) -> dict[str, Any]:
    """What decides the results: the config minus free text, demonstrations by content.

    A factor at the paper's value is left out (and one demonstration is hashed as the
    single ``demonstration_sha256``), so configs written before the factors existed keep
    their hash.
    """
    data = config_to_dict(study.config)
    for key in ("$schema", "name", "description", "demonstration", "demonstrations"):
        data.pop(key, None)
    if tuple(data["lip_rules"]) == DEFAULT_LIP_RULES:
        del data["lip_rules"]
    if data["candidate_search"] is False:
        del data["candidate_search"]
    for tool in (data.get("tools") or {}).values():
        tool.pop("source", None)  # free text
    if study.config.demonstrations is None:
        data["demonstration_sha256"] = study.demonstrations[0].sha256
    else:
        data["demonstrations_sha256"] = {d.name: d.sha256 for d in study.demonstrations}
    return data


def config_hash(study: Study) -> str:
    """SHA-256 of the canonical JSON of everything that decides the results."""
    text = json.dumps(hashed_view(study), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def flatten(data: Any, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """(dotted key, leaf value) pairs of nested mappings."""
    if isinstance(data, Mapping):
        for k, v in data.items():
            yield from flatten(v, f"{prefix}.{k}" if prefix else str(k))
    else:
        yield prefix, data
