"""The resolved study: a validated config with its demonstrations found on disk (by folder or
glob), the units of work it holds, and its hash (what decides the results)."""

from __future__ import annotations

import contextlib
import glob
import hashlib
import json
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

from planner.data import DATA_ROOT
from planner.study.errors import ExperimentConfigError
from planner.study.experiment import (
    DEFAULT_LIP_RULES,
    ExperimentConfig,
    Variant,
    config_to_dict,
    parse_config,
)

__all__ = [
    "DemonstrationSource",
    "InstanceKey",
    "Study",
    "config_hash",
    "demonstration_digest",
    "flatten",
    "hashed_view",
    "load_study",
    "study_from_dict",
]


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
        else [*([base_dir] if base_dir is not None else []), DATA_ROOT]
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
            (then :data:`planner.data.DATA_ROOT`, the repository in a checkout).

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
