"""One-sided lower confidence bounds on a success probability from k successes in n trials.

With confidence ``c`` (δ = 1 − c) the bound ``L(k, n)`` satisfies ``P(L ≤ p) ≥ c`` for every
true success probability ``p``:

- **Clopper–Pearson** (exact): ``L`` is the δ quantile of Beta(k, n − k + 1)
  (``scipy.stats.beta.ppf``), 0 when k = 0. The tightest bound that holds for every p.
- **Hoeffding**: ``L = max(0, k/n − sqrt(ln(1/δ) / (2n)))``, from
  ``P(p̂ − p ≥ t) ≤ exp(−2 n t²)``. Looser; the form of the lab's PAC certificate (ε = 0.2,
  δ = 0.05 needs n ≥ ln(1/δ)/(2ε²) ≈ 37.4 instances for ε-accuracy).
"""

from __future__ import annotations

import math
from enum import StrEnum

from scipy.stats import beta

from planner.errors import parse_choice
from planner.library.errors import LibraryError

__all__ = ["BoundMethod", "hoeffding_instances", "lower_bound"]


class BoundMethod(StrEnum):
    CLOPPER_PEARSON = "clopper-pearson"
    HOEFFDING = "hoeffding"

    @classmethod
    def parse(cls, value: BoundMethod | str) -> BoundMethod:
        return parse_choice(cls, value, "bound", LibraryError)


def _check(successes: int, trials: int, confidence: float) -> None:
    if not (isinstance(confidence, int | float) and 0.0 < confidence < 1.0):
        raise LibraryError(f"confidence must be in (0, 1), got {confidence!r}")
    if not 0 <= successes <= trials:
        raise LibraryError(f"need 0 ≤ successes ≤ trials, got {successes} of {trials}")


def lower_bound(
    successes: int,
    trials: int,
    confidence: float,
    method: BoundMethod | str = BoundMethod.CLOPPER_PEARSON,
) -> float:
    """One-sided lower bound on the success probability (module docstring); 0 for no trials.

    Raises:
        LibraryError: Confidence outside (0, 1), successes outside [0, trials], or an
            unknown method.
    """
    method = BoundMethod.parse(method)
    _check(successes, trials, confidence)
    if trials == 0 or successes == 0:
        return 0.0
    delta = 1.0 - confidence
    if method is BoundMethod.CLOPPER_PEARSON:
        return float(beta.ppf(delta, successes, trials - successes + 1))
    return max(0.0, successes / trials - math.sqrt(math.log(1.0 / delta) / (2.0 * trials)))


def hoeffding_instances(epsilon: float, confidence: float) -> int:
    """Instances a region needs for Hoeffding's ε-accurate estimate at ``confidence``."""
    if not 0.0 < epsilon < 1.0:
        raise LibraryError(f"epsilon must be in (0, 1), got {epsilon!r}")
    _check(0, 0, confidence)
    return math.ceil(math.log(1.0 / (1.0 - confidence)) / (2.0 * epsilon**2))
