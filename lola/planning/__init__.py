"""Planning: the step planner, the global path, the ideal motion (paper 3.1, 4.3, 5).

``plan_footsteps``, ``dijkstra_footsteps``, ``FootstepPlan``, ``StepPlannerConfig``
(:mod:`lola.planning.step_planner`), ``Footstep`` (:mod:`lola.planning.types`) and
``plan_global_path`` (:mod:`lola.planning.global_path`) are importable from here; they are
loaded on first use, so that importing a submodule does not load numba's kernels or OMPL.
"""

from importlib import import_module

_PUBLIC = {
    "plan_footsteps": "lola.planning.step_planner",
    "dijkstra_footsteps": "lola.planning.step_planner",
    "FootstepPlan": "lola.planning.step_planner",
    "StepPlannerConfig": "lola.planning.step_planner",
    "Footstep": "lola.planning.types",
    "plan_global_path": "lola.planning.global_path",
}

__all__ = sorted(_PUBLIC)


def __getattr__(name: str):
    if name in _PUBLIC:
        return getattr(import_module(_PUBLIC[name]), name)
    raise AttributeError(f"module 'lola.planning' has no attribute {name!r}")
