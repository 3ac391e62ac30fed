"""The paper's study protocol as constants (REFERENCE §2): categories, exponents, groups.

The 4 passive × 4 primary size categories give 16 groups; the canonical group number is
``4 · passive_index + primary_index`` in :data:`CATEGORIES` order (paper order, the rows and
columns of Tables I and II).
"""

from __future__ import annotations

__all__ = [
    "CATEGORIES",
    "CATEGORY_TITLES",
    "GROUP_COUNT",
    "N_PAIRINGS",
    "PAPER_N_VALUES",
    "categories_of",
    "column_order",
    "column_title",
    "group_number",
]

CATEGORIES: tuple[str, ...] = ("fat_tall", "fat_short", "thin_tall", "thin_short")
CATEGORY_TITLES: dict[str, str] = {
    "fat_tall": "Fat Tall",
    "fat_short": "Fat Short",
    "thin_tall": "Thin Tall",
    "thin_short": "Thin Short",
}
GROUP_COUNT = len(CATEGORIES) ** 2
PAPER_N_VALUES: tuple[float, ...] = (0.5, 0.7, 1.0, 1.5, 2.0, 2.5, 4.0, 5.0, 7.0, 8.0)
N_PAIRINGS: tuple[str, ...] = ("same", "independent")


def group_number(passive_category: str, primary_category: str) -> int:
    """Canonical group number (0–15) of a (passive, primary) category pair."""
    return len(CATEGORIES) * CATEGORIES.index(passive_category) + CATEGORIES.index(primary_category)


def categories_of(group: int) -> tuple[str, str]:
    """(passive category, primary category) of a canonical group number."""
    return CATEGORIES[group // len(CATEGORIES)], CATEGORIES[group % len(CATEGORIES)]


def column_title(column: str) -> str:
    """Table heading of a row or column: a size category's (``Fat Tall``), else its name
    (a scoop study's tool, ``ladle``)."""
    return CATEGORY_TITLES.get(column, column)


def column_order(cells: dict[tuple[str, str], int]) -> tuple[list[str], list[str]]:
    """(passive categories, columns) present in ``cells`` ((passive, column) → group
    number), in table order: size categories in :data:`CATEGORIES` order, other columns (a
    scoop study's tools) in the order of their group numbers (the config's)."""

    def key(name: str, index: int) -> tuple[int, int]:
        groups = [g for k, g in cells.items() if k[index] == name]
        return (CATEGORIES.index(name), 0) if name in CATEGORIES else (len(CATEGORIES), min(groups))

    passives = sorted({k[0] for k in cells}, key=lambda n: key(n, 0))
    columns = sorted({k[1] for k in cells}, key=lambda n: key(n, 1))
    return passives, columns
