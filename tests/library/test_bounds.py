"""The lower confidence bounds hold at their confidence level (pure maths, fast)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import binom

from planner.library.bounds import BoundMethod, hoeffding_instances, lower_bound
from planner.library.errors import LibraryError

CASES = [(p, n) for p in (0.2, 0.5, 0.8, 0.95) for n in (5, 16, 40)]


def _bounds(n: int, confidence: float, method: BoundMethod) -> np.ndarray:
    return np.array([lower_bound(k, n, confidence, method) for k in range(n + 1)])


@pytest.mark.parametrize("method", list(BoundMethod))
@pytest.mark.parametrize(("p", "n"), CASES)
def test_bound_holds_over_repeated_seeds(method: BoundMethod, p: float, n: int) -> None:
    # A synthetic region of known success probability p: n instances per evaluation, 4000
    # evaluations from independent seeds. The bound must sit at or below p in at least a
    # `confidence` share of them (less 3 standard errors of the Monte-Carlo share).
    confidence, repeats = 0.9, 4000
    bounds = _bounds(n, confidence, method)
    held = [bounds[np.random.default_rng(seed).binomial(n, p)] <= p for seed in range(repeats)]
    share = float(np.mean(held))
    slack = 3 * math.sqrt(confidence * (1 - confidence) / repeats)
    assert share >= confidence - slack, f"{method} held in {share:.3f} of {repeats}"


@pytest.mark.parametrize("method", list(BoundMethod))
@pytest.mark.parametrize(("p", "n"), CASES)
def test_bound_holds_exactly_under_the_binomial_law(method: BoundMethod, p: float, n: int) -> None:
    # The same property without sampling: P(L(K) ≤ p) for K ~ Binomial(n, p).
    confidence = 0.95
    bounds = _bounds(n, confidence, method)
    coverage = float(sum(binom.pmf(k, n, p) for k in range(n + 1) if bounds[k] <= p))
    assert coverage >= confidence - 1e-12


def test_clopper_pearson_is_tight_where_it_has_a_closed_form() -> None:
    # All n passed: L = δ^(1/n), the p at which n passes in a row have probability δ.
    for n in (1, 7, 37):
        assert lower_bound(n, n, 0.95) == pytest.approx(0.05 ** (1 / n), rel=1e-9)
    assert lower_bound(0, 10, 0.95) == 0.0
    assert lower_bound(0, 0, 0.95) == 0.0


def test_hoeffding_is_its_formula_and_the_lab_instance_count() -> None:
    assert lower_bound(30, 40, 0.95, "hoeffding") == pytest.approx(
        0.75 - math.sqrt(math.log(20) / 80)
    )
    assert lower_bound(1, 40, 0.95, "hoeffding") == 0.0  # clipped at 0
    # The lab's ε = 0.2, δ = 0.05: ln(20) / (2 · 0.04) = 37.4 → 38 instances.
    assert hoeffding_instances(0.2, 0.95) == 38


def test_more_confidence_gives_a_lower_bound() -> None:
    assert lower_bound(8, 10, 0.99) < lower_bound(8, 10, 0.9) < 0.8


@pytest.mark.parametrize(
    ("k", "n", "confidence", "method"),
    [(1, 2, 1.0, "clopper-pearson"), (3, 2, 0.9, "clopper-pearson"), (1, 2, 0.9, "wilson")],
)
def test_bad_arguments_are_refused(k: int, n: int, confidence: float, method: str) -> None:
    with pytest.raises(LibraryError):
        lower_bound(k, n, confidence, method)
