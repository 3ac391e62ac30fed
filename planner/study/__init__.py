"""Studies of the planner over many instances: the paper's kinematic simulation (REFERENCE §2)
over one or many demonstrations and planner variants, on this machine or a Ray cluster.

One concern per module, imported in this order (none imports a later one):
:mod:`~planner.study.errors`, :mod:`~planner.study.protocol` (categories, groups),
:mod:`~planner.study.config` (the config file as pydantic models, the resolved
:class:`Study`, its hash; in :mod:`~planner.study.ranges`, :mod:`~planner.study.experiment` and
:mod:`~planner.study.resolved`), :mod:`~planner.study.sampling` (the seeded draws),
:mod:`~planner.study.results` (rows, the CSV store and its metadata),
:mod:`~planner.study.worker` (plans one instance, under every backend),
:mod:`~planner.study.pool` and :mod:`~planner.study.ray_backend` (backends of any worker type),
:mod:`~planner.study.drive` (units through a backend: progress, Ctrl-C, SIGTERM; shared with
:mod:`planner.library`), :mod:`~planner.study.runner` (resampling, resume),
:mod:`~planner.study.summary` (the numbers), :mod:`~planner.study.figures`,
:mod:`~planner.study.report` (``REPORT.md``).
"""

from planner.study.config import (
    ExperimentConfig,
    InstanceKey,
    Study,
    Variant,
    config_hash,
    config_json_schema,
    config_to_dict,
    load_study,
    parse_config,
    study_from_dict,
)
from planner.study.errors import (
    BackendError,
    ExperimentConfigError,
    ResultsConfigMismatchError,
    ResultsFileError,
)
from planner.study.protocol import CATEGORIES, CATEGORY_TITLES, PAPER_N_VALUES
from planner.study.results import COLUMNS, ResultRow, meta_path_for, read_meta, read_results
from planner.study.runner import BACKENDS, RunSummary, run_experiment
from planner.study.sampling import SampledInstance, sample_instance

__all__ = [
    "BACKENDS",
    "CATEGORIES",
    "CATEGORY_TITLES",
    "COLUMNS",
    "PAPER_N_VALUES",
    "BackendError",
    "ExperimentConfig",
    "ExperimentConfigError",
    "InstanceKey",
    "ResultRow",
    "ResultsConfigMismatchError",
    "ResultsFileError",
    "RunSummary",
    "SampledInstance",
    "Study",
    "Variant",
    "config_hash",
    "config_json_schema",
    "config_to_dict",
    "load_study",
    "meta_path_for",
    "parse_config",
    "read_meta",
    "read_results",
    "run_experiment",
    "sample_instance",
    "study_from_dict",
]
