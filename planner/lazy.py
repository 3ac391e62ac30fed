"""Libraries imported on first use, for modules that a light path never needs them for.

Reading a recording or a second look at a prepared one (:mod:`planner.prepared_cache`) needs
the joint limits and the task's types, not kinematics: ``pin = lazy_module("pinocchio")`` at
the top of such a module costs nothing until ``pin.<name>`` is first read (pinocchio's own
import is ~0.1 s of CPU). Each name read is then kept on the stand-in, so later reads cost what
a module attribute costs. For type checkers, import the real module under ``TYPE_CHECKING``.
"""

from __future__ import annotations

import importlib
import types

__all__ = ["lazy_module"]


class _LazyModule(types.ModuleType):
    """Stands for the module of its name and imports it on the first attribute read."""

    def __getattr__(self, name: str) -> object:
        value = getattr(importlib.import_module(self.__name__), name)
        setattr(self, name, value)
        return value


def lazy_module(name: str) -> types.ModuleType:
    """A stand-in for module ``name`` that imports it when one of its attributes is read."""
    return _LazyModule(name)
