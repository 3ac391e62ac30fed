"""The experiment config file as a pydantic model (:class:`ExperimentConfig`, its
:class:`Variant` factors), read from and written to JSON, and its JSON schema; the format is
described in :mod:`planner.study.config`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Annotated, Any, Literal, NamedTuple

from pydantic import (
    AfterValidator,
    BaseModel,
    Field,
    ValidationError,
    model_validator,
)

from planner.cframes import LipRule
from planner.containers import MAX_EXPONENT, MIN_EXPONENT, Container
from planner.defaults import WALL_M
from planner.errors import ContainerError
from planner.options import TILT_THRESHOLD_RANGE_DEG
from planner.study.errors import ExperimentConfigError
from planner.study.protocol import CATEGORIES
from planner.study.ranges import (
    BoolFactor,
    Categories,
    ContainerSampling,
    Integer,
    LipRules,
    Methods,
    Number,
    TableArea,
    Text,
    ToolSampling,
    _AtKeyError,
    _distinct,
    _Model,
)
from planner.tasks import TaskKind

__all__ = [
    "DEFAULT_LIP_RULES",
    "ExperimentConfig",
    "Variant",
    "config_json_schema",
    "config_to_dict",
    "parse_config",
]

DEFAULT_LIP_RULES: tuple[str, ...] = (LipRule.PAPER.value,)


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
        None, description="one demonstration folder (relative to the config, then the data root)"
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
        gt=TILT_THRESHOLD_RANGE_DEG[0],
        lt=TILT_THRESHOLD_RANGE_DEG[1],
        description="pouring starts at this tilt from vertical [deg] (planner.options)",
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
                            Container(a, a, n, h, wall_m=WALL_M)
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
