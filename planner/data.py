"""Where the shipped data is: demonstrations, container presets, study configs, the web page.

The data lives in the top-level ``assets/`` and ``static/`` folders of the source tree. A
source checkout (or an editable install) reads them there; a regular install (``pip install
.``, a wheel) gets copies under ``<prefix>/share/motion-transfer/`` (setuptools
``data-files``, see ``pyproject.toml``), which is where this module looks when the source
tree is not beside the code. Every module and script finds shipped files through these names.
"""

from __future__ import annotations

import sys
import sysconfig
from pathlib import Path

__all__ = [
    "ASSETS_DIR",
    "DATA_ROOT",
    "DEMONSTRATIONS_DIR",
    "EXPERIMENTS_DIR",
    "OBJECTS_PATH",
    "STATIC_DIR",
    "data_root",
]

SHARE_NAME = "motion-transfer"
# A folder holds the shipped data when it has both of these.
_MARKERS = (Path("assets") / "objects.json", Path("static") / "index.html")


def _candidates() -> list[Path]:
    source_tree = Path(__file__).resolve().parents[1]
    # The install's own prefix, then a ``pip install --user`` one.
    prefixes = [
        sysconfig.get_path("data"),
        sys.prefix,
        sysconfig.get_path("data", sysconfig.get_preferred_scheme("user")),
    ]
    return [source_tree, *(Path(p) / "share" / SHARE_NAME for p in prefixes)]


def data_root() -> Path:
    """The folder holding ``assets/`` and ``static/``: the source tree if the code runs from
    one, else the installed copy. Falls back to the source tree (so that errors name it)."""
    candidates = _candidates()
    for root in candidates:
        if all((root / marker).is_file() for marker in _MARKERS):
            return root
    return candidates[0]


DATA_ROOT = data_root()
ASSETS_DIR = DATA_ROOT / "assets"
DEMONSTRATIONS_DIR = ASSETS_DIR / "demonstrations"
EXPERIMENTS_DIR = ASSETS_DIR / "experiments"
OBJECTS_PATH = ASSETS_DIR / "objects.json"
STATIC_DIR = DATA_ROOT / "static"
