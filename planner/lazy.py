"""Libraries imported on first use, for modules that a light path never needs them for.

Reading a recording or a second look at a prepared one (:mod:`planner.prepared_cache`) needs
the joint limits and the task's types, not kinematics: ``pin = lazy_module("pinocchio",
globals())`` at the top of such a module costs nothing until ``pin.<name>`` is first read
(pinocchio's own import is ~0.1 s of CPU). That first read imports the module and puts it in
place of the stand-in in the module's namespace, so later reads are those of the real module
(a stand-in's attribute read costs ~6 × a module's: too slow for the kinematics' inner loops).
For type checkers, import the real module under ``TYPE_CHECKING``.
"""

from __future__ import annotations

import importlib
import types
from typing import Any

__all__ = ["lazy_module"]


class _LazyModule(types.ModuleType):
    """Stands for the module of its name in ``namespace`` until an attribute is read."""

    def __init__(self, name: str, namespace: dict[str, Any]) -> None:
        super().__init__(name)
        self._namespace = namespace

    def __getattr__(self, name: str) -> object:
        module = importlib.import_module(self.__name__)
        for key, value in list(self._namespace.items()):
            if value is self:
                self._namespace[key] = module
        return getattr(module, name)


def lazy_module(name: str, namespace: dict[str, Any]) -> types.ModuleType:
    """A stand-in for module ``name`` that, when one of its attributes is read, imports it and
    takes its place in ``namespace`` (the calling module's ``globals()``)."""
    return _LazyModule(name, namespace)
