"""The feet's footstep-modification state as the prediction models see it (paper 5.3)."""

import numpy as np

from lola.planning.motion import FootstepModification, PlannedMotion
from lola.planning.prediction_trajectories import FOOT_INDEX, FootOffsets


def foot_offsets_T(modification: FootstepModification | None, trajectories, t_s: float,
                   plan: PlannedMotion | None = None) -> FootOffsets:
    """The feet's current modification state in the heading axes of T, relative to the
    plan the trajectories were built from: a modification of a step that this plan already
    contains as landed (or one not yet lifted off) is no offset."""
    if modification is None:
        return FootOffsets()
    if plan is not None:
        times = plan.step_times(modification.step_index)
        if times is None or t_s < times[1]:
            return FootOffsets()
    f = FOOT_INDEX[modification.foot]
    p, v, a = modification.evaluate(t_s)
    pos = np.zeros((2, 2))
    vel = np.zeros((2, 2))
    acc = np.zeros((2, 2))
    target = np.zeros((2, 2))
    t_end = np.full(2, -np.inf)
    pos[f] = trajectories.world_to_heading(p)
    vel[f] = trajectories.world_to_heading(v)
    acc[f] = trajectories.world_to_heading(a)
    target[f] = trajectories.world_to_heading(modification.delta_L_W)
    t_end[f] = modification.t1_s
    return FootOffsets(pos, vel, acc, target, t_end)
