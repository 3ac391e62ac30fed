"""The experiment config: the file format as pydantic models, and the study it resolves to.

Its parts: :mod:`~planner.study.ranges` (field types, sampling ranges),
:mod:`~planner.study.experiment` (the config model, JSON in and out, the schema),
:mod:`~planner.study.resolved` (the study with its demonstrations, its hash).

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

from planner.study.experiment import (
    DEFAULT_LIP_RULES,
    ExperimentConfig,
    Variant,
    config_json_schema,
    config_to_dict,
    parse_config,
)
from planner.study.ranges import (
    ContainerSampling,
    HeightRanges,
    Interval,
    TableArea,
    ToolSampling,
    WidthRanges,
)
from planner.study.resolved import (
    DemonstrationSource,
    InstanceKey,
    Study,
    config_hash,
    demonstration_digest,
    flatten,
    hashed_view,
    load_study,
    study_from_dict,
)

__all__ = [
    "DEFAULT_LIP_RULES",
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
    "flatten",
    "hashed_view",
    "load_study",
    "parse_config",
    "study_from_dict",
]
