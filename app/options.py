"""What a planning request may tune: :class:`planner.options.PlanningOptions`, validated at
construction in the planner (the service, its workers and the scene import it from here)."""

from __future__ import annotations

from planner.options import PlanningOptions

__all__ = ["PlanningOptions"]
