"""planner.study.sampling: seeded draws inside their categories."""

from __future__ import annotations

import math
from collections import Counter

from planner.study import CATEGORIES, load_study, parse_config, sample_instance
from study.support import PAPER_CONFIG, tiny_config_dict


def test_sampling_is_reproducible_and_inside_the_category() -> None:
    config = load_study(PAPER_CONFIG).config
    for g, passive_cat, primary_cat in config.groups:
        for i in (0, 57, 199):
            s = sample_instance(config, g, i)
            assert s == sample_instance(config, g, i)
            assert s != sample_instance(config, g, i, attempt=1)
            assert (s.passive_category, s.primary_category) == (passive_cat, primary_cat)
            assert config.passive.category(s.passive.a, s.passive.b, s.passive.h) == passive_cat
            assert config.primary.category(s.primary.a, s.primary.b, s.primary.h) == primary_cat
            assert s.primary.n == s.passive.n == config.n_values[i % 10]
            assert config.table.x_m.low <= s.x_m < config.table.x_m.high
            assert config.table.y_m.low <= s.y_m < config.table.y_m.high
            yaw = config.table.yaw_deg
            assert math.radians(yaw.low) <= s.yaw_rad < math.radians(yaw.high)


def test_independent_n_pairing_draws_the_passive_n_from_the_list() -> None:
    config = parse_config(tiny_config_dict(n_pairing="independent", n_values=[0.5, 2.0, 8.0]))
    passive_n = {sample_instance(config, 5, 0, k).passive.n for k in range(40)}
    assert passive_n == {0.5, 2.0, 8.0}
    assert {sample_instance(config, 5, 0, k).primary.n for k in range(40)} == {0.5}
    assert [config.n_of(i) for i in range(4)] == [0.5, 2.0, 8.0, 0.5]


def test_every_n_gets_instances_per_n_instances() -> None:
    config = load_study(PAPER_CONFIG).config
    counts = Counter(config.n_of(i) for i in range(config.instances_per_group))
    assert counts == dict.fromkeys(config.n_values, config.instances_per_n)


def test_sampling_does_not_depend_on_the_selected_groups_or_the_factors() -> None:
    full = load_study(PAPER_CONFIG).config
    g = 4 * CATEGORIES.index("fat_short") + CATEGORIES.index("thin_tall")
    subset = parse_config(
        {**tiny_config_dict(passive_categories=["fat_short"]), "n_values": list(full.n_values)}
        | {"instances_per_n": 20}
    )
    factors = parse_config(
        {**tiny_config_dict(), "n_values": list(full.n_values)}
        | {"instances_per_n": 20, "lip_rules": ["demonstration"], "candidate_search": True}
    )
    assert sample_instance(full, g, 33, 2) == sample_instance(subset, g, 33, 2)
    assert sample_instance(full, g, 33, 2) == sample_instance(factors, g, 33, 2)


def test_study_units_cover_every_demonstration_and_variant_evenly() -> None:
    from planner.study import study_from_dict
    from study.support import many_config_dict

    study = study_from_dict(many_config_dict(instances_per_n=2))
    keys = study.instance_keys()
    assert len(keys) == len(set(keys)) == study.instance_count == 2 * 2 * 1 * 2
    first_half = keys[: len(keys) // 2]
    assert {k.instance for k in first_half} == {0}  # index-major
    assert {(k.demonstration, k.variant) for k in first_half} == {
        (d.name, v.label) for d in study.demonstrations for v in study.variants
    }
