"""Parameter optimization (paper 4.4): a planned step checked with the whole robot.

Before a step is executed, its planned motion (the ideal motion's task-space targets from
the step's start to its touch-down) is integrated with local control's own velocity IK
(:class:`lola.control.inverse_kinematics.VelocityIK`, the same code, on its own model), and
the robot's full collision model R_coll (every proximity geometry of the robot model) is
checked against E along the swing with SceneGraph's signed-distance queries
(:class:`SwingCollisionChecker`). A predicted clearance below ``min_clearance_m``, a joint
at its limit or a target the IK cannot track changes the step's swing parameters (swing
height, apex share, step time; :func:`candidate_changes`), cheapest change first; the
first variant that passes is walked. If none passes, the step is rejected (the caller asks
the A* for another foothold) and the variant with the largest clearance is kept.

E's obstacles become Drake shapes conservatively (:func:`obstacle_shapes`): an obstacle
flagged convex is the convex hull of its SSV cores, a point SSV a sphere, a line SSV a
capsule, a triangle SSV a 2 mm thick prism; an SSV radius is subtracted from the distance
(exact for the hull grown by that radius). A foot geometry whose closest obstacle point
lies on a steppable surface's plane, with the foot above it, stands (or lands) on that
surface: neither a collision nor a clearance (as in the evaluation's collision count).
"""


from dataclasses import asdict, dataclass, field, replace
import logging
import math
import time

import numpy as np

from lola.control.inverse_kinematics import VelocityIK, VelocityIKConfig, settle
from lola.planning.ideal_motion import IdealMotionOptions
from lola.planning.swing import MAX_HEEL_LIFT_DEG
from lola.planning.types import Footstep, WalkingParameters
from lola.robot.parameters import FOOT_BODIES, TOE_BODIES
from lola.world.environment import EnvironmentModel

__all__ = ["ParameterOptimizationConfig", "ParameterOptimizer", "StepCheck",
           "SwingCollisionChecker", "candidate_changes", "obstacle_shapes"]

_log = logging.getLogger(__name__)

#: Half thickness of the prism that stands for a triangle SSV [m].
TRIANGLE_HALF_THICKNESS_M = 0.001
#: Radius given to a zero-radius point or line SSV [m] (Drake's shapes need one).
MIN_SHAPE_RADIUS_M = 0.001
#: A foot geometry's closest obstacle point within this of a steppable surface's plane
#: (and inside its polygon by this) is on the surface [m].
ON_SURFACE_TOL_M = 0.005
#: The pattern's apex share (a step's ``swing_apex_share`` None).
DEFAULT_APEX_SHARE = IdealMotionOptions().swing_apex_share
#: The bodies that stand on surfaces.
_STANDING_BODIES = frozenset(FOOT_BODIES.values()) | frozenset(TOE_BODIES.values())


@dataclass
class ParameterOptimizationConfig:
    """Parameters of the step check (lengths m, times s, shares unitless).

    min_clearance_m: the smallest predicted clearance of R_coll to E along the swing.
    reject_clearance_m: when no variant reaches min_clearance_m, the best trackable one is
    still walked (logged, ``below_margin`` in the record) if its predicted clearance is at
    least this (the reactive avoidance keeps the rest of the margin); below it the
    foothold is rejected.
    ik_dt_s: the IK's integration step along the planned motion; query_every: the
    clearance is queried every this many IK steps of the swing. settle_iterations: IK
    cycles on the step's first target before integrating (from the previous check's end).
    swing_height_additions_m, apex_shares, hold_shares (the apex height held for this
    share of the swing, around its middle), step_time_additions_s: the variants tried
    (:func:`candidate_changes`); max_swing_height_m bounds the swing height.
    max_tracking_error_m: a larger remaining IK task error (m or rad) along the step is
    a kinematic failure (the target is out of reach). heel_lift_deg: a variant the IK
    cannot track is tried again with this heel-first lift of the swing foot
    (``lola.planning.swing.heel_lift``: a trailing foot that rises steeply otherwise
    needs more ankle dorsiflexion than the ankle has); 0: never.
    """

    enabled: bool = True
    min_clearance_m: float = 0.01
    reject_clearance_m: float = 0.0
    ik_dt_s: float = 0.01
    query_every: int = 2
    settle_iterations: int = 40
    swing_height_additions_m: list[float] = field(default_factory=lambda: [0.03, 0.06, 0.09])
    apex_shares: list[float] = field(default_factory=lambda: [0.5, 0.35, 0.65])
    hold_shares: list[float] = field(default_factory=lambda: [0.3])
    step_time_additions_s: list[float] = field(default_factory=lambda: [0.0, 0.2])
    max_swing_height_m: float = 0.25
    max_tracking_error_m: float = 0.02
    query_distance_m: float = 0.05
    heel_lift_deg: float = 10.0

    def validate(self) -> None:
        """Raise ValueError naming the field of a value the check cannot use."""
        if not (math.isfinite(self.reject_clearance_m)
                and self.reject_clearance_m <= self.min_clearance_m):
            raise ValueError(f"reject_clearance_m must be finite and <= min_clearance_m, got "
                             f"{self.reject_clearance_m}")
        for name in ("min_clearance_m", "max_swing_height_m", "query_distance_m"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {v}")
        if not (math.isfinite(self.ik_dt_s) and 0.0 < self.ik_dt_s <= 0.02):
            raise ValueError(f"ik_dt_s must be in (0, 0.02] s, got {self.ik_dt_s}")
        for name in ("query_every", "settle_iterations"):
            v = getattr(self, name)
            if int(v) != v or v < (1 if name == "query_every" else 0):
                raise ValueError(f"{name} must be a positive int, got {v}")
        if not all(0.0 < a < 1.0 for a in self.apex_shares) or not self.apex_shares:
            raise ValueError(f"apex_shares must be in (0, 1), got {self.apex_shares}")
        if not all(0.0 <= a < 0.8 for a in self.hold_shares):
            raise ValueError(f"hold_shares must be in [0, 0.8), got {self.hold_shares}")
        for name in ("swing_height_additions_m", "step_time_additions_s"):
            v = getattr(self, name)
            if not all(math.isfinite(a) and a >= 0.0 for a in v):
                raise ValueError(f"{name} must be finite and >= 0, got {v}")
        if not (math.isfinite(self.heel_lift_deg)
                and 0.0 <= self.heel_lift_deg <= MAX_HEEL_LIFT_DEG):
            raise ValueError(f"heel_lift_deg must be in [0, {MAX_HEEL_LIFT_DEG:g}], got "
                             f"{self.heel_lift_deg}")
        if not (math.isfinite(self.max_tracking_error_m) and self.max_tracking_error_m > 0):
            raise ValueError(f"max_tracking_error_m must be > 0, got {self.max_tracking_error_m}")


def _triangle_prism(points: np.ndarray) -> np.ndarray:
    n = np.cross(points[1] - points[0], points[2] - points[0])
    n = n / np.linalg.norm(n) * TRIANGLE_HALF_THICKNESS_M
    return np.vstack([points + n, points - n])


def obstacle_shapes(obstacle) -> list[tuple[object, object, float]]:
    """[(Drake shape, X_WG RigidTransform, radius to subtract from its distances [m])] that
    contain ``obstacle`` (an E obstacle of SSVs; see the module docstring)."""
    from pydrake.geometry import Capsule, Convex, Sphere
    from pydrake.math import RigidTransform, RotationMatrix

    ssvs = obstacle.ssvs
    if obstacle.convex and len(ssvs) > 1:
        pts = np.vstack([s.points_m for s in ssvs])
        r = max(s.radius_m for s in ssvs)
        centre = pts.mean(axis=0)
        extent = np.linalg.svd(pts - centre, compute_uv=False)
        if extent.size < 3 or extent[-1] < 1e-9:  # flat: thicken it
            tri = [s.points_m for s in ssvs if s.kind == "triangle"]
            if tri:
                pts = np.vstack([pts] + [_triangle_prism(t) for t in tri])
        return [(Convex((pts - centre).T, f"E {obstacle.id}"), RigidTransform(centre), r)]
    out = []
    for s in ssvs:
        p = s.points_m
        if s.kind == "point":
            r = max(s.radius_m, MIN_SHAPE_RADIUS_M)
            out.append((Sphere(r), RigidTransform(p[0]), 0.0))
        elif s.kind == "line":
            r = max(s.radius_m, MIN_SHAPE_RADIUS_M)
            axis = p[1] - p[0]
            length = float(np.linalg.norm(axis))
            R = RotationMatrix.MakeFromOneVector(axis / length, 2)
            out.append((Capsule(r, length), RigidTransform(R, 0.5 * (p[0] + p[1])), 0.0))
        else:
            pts = _triangle_prism(p)
            centre = pts.mean(axis=0)
            out.append((Convex((pts - centre).T, f"E {obstacle.id}"), RigidTransform(centre),
                        s.radius_m))
    return out


class SwingCollisionChecker:
    """R_coll (the robot model's proximity geometries) against E's obstacles, by
    SceneGraph's signed-distance queries, at given robot configurations.

    A MultibodyPlant of its own (LOLA only, no ground) with E's obstacles as world
    geometry; robot-robot pairs are filtered out. :meth:`clearance` gives the smallest
    signed distance at one configuration (the IK's 31 positions).
    """

    def __init__(self, environment: EnvironmentModel, query_distance_m: float = 0.05):
        from pydrake.geometry import CollisionFilterDeclaration, GeometrySet, ProximityProperties
        from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
        from pydrake.systems.framework import DiagramBuilder

        from lola.robot.model import add_lola, robot_geometry_ids

        self.environment = environment
        self.version = environment.version
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        add_lola(plant)
        self._obstacle = {}  # GeometryId -> (obstacle name, radius to subtract [m])
        for o in environment.obstacles:
            for k, (shape, X, r) in enumerate(obstacle_shapes(o)):
                g = plant.RegisterCollisionGeometry(plant.world_body(), X, shape,
                                                    f"E:{o.id}:{k}", ProximityProperties())
                self._obstacle[g] = (o.name or str(o.id), r)
        plant.Finalize()
        self.plant = plant
        # the query reaches query_distance_m beyond the largest radius still to subtract
        self.query_distance_m = float(query_distance_m)
        self._query_reach_m = self.query_distance_m + max(
            (r for _, r in self._obstacle.values()), default=0.0)
        self._diagram = builder.Build()
        self._context = self._diagram.CreateDefaultContext()
        self._plant_context = plant.GetMyMutableContextFromRoot(self._context)
        self._robot = robot_geometry_ids(plant, scene_graph.model_inspector())
        scene_graph.collision_filter_manager(
            scene_graph.GetMyMutableContextFromRoot(self._context)).Apply(
            CollisionFilterDeclaration().ExcludeWithin(GeometrySet(list(self._robot))))
        self._query_port = plant.get_geometry_query_input_port()

    def _on_surface(self, p_obstacle: np.ndarray, p_robot: np.ndarray) -> bool:
        s = self.environment.surface_at(float(p_obstacle[0]), float(p_obstacle[1]),
                                        tol_m=ON_SURFACE_TOL_M)
        if s is None:
            return False
        top = float(s.height_at(float(p_obstacle[0]), float(p_obstacle[1])))
        return (abs(float(p_obstacle[2]) - top) <= ON_SURFACE_TOL_M
                and float(p_robot[2]) >= top - ON_SURFACE_TOL_M)

    def clearance(self, q: np.ndarray) -> tuple[float, str | None, object]:
        """(smallest signed distance of R_coll to E [m] at configuration q (capped at
        query_distance_m), the robot body at it, the obstacle's name)."""
        self.plant.SetPositions(self._plant_context, q)
        query = self._query_port.Eval(self._plant_context)
        best = (self.query_distance_m, None, None)
        if not self._obstacle:
            return best
        for pair in query.ComputeSignedDistancePairwiseClosestPoints(self._query_reach_m):
            if pair.id_A in self._obstacle:
                g_o, g_r, p_o, p_r = pair.id_A, pair.id_B, pair.p_ACa, pair.p_BCb
            elif pair.id_B in self._obstacle:
                g_o, g_r, p_o, p_r = pair.id_B, pair.id_A, pair.p_BCb, pair.p_ACa
            else:
                continue
            body = self._robot.get(g_r)
            if body is None:
                continue
            name, r = self._obstacle[g_o]
            d = float(pair.distance) - r
            if d >= best[0]:
                continue
            if body in _STANDING_BODIES and self._on_surface(
                    query.GetPoseInWorld(g_o) @ p_o, query.GetPoseInWorld(g_r) @ p_r):
                continue
            best = (d, body, name)
        return best


@dataclass(frozen=True)
class StepCheck:
    """The check of one planned step: the smallest predicted clearance [m] of R_coll to E
    along its swing (None: nothing within the query distance), the body and obstacle at it
    and the time [s]; the smallest joint limit margin [rad] and the largest IK task error
    (m, rad) along the step; ``trackable`` (no joint past its limit, the task error within
    max_tracking_error_m) and ``ok`` (trackable and at least min_clearance_m clear)."""

    clearance_m: float | None
    body: str | None
    obstacle: str | None
    t_s: float | None
    min_limit_margin_rad: float
    max_task_error: float
    trackable: bool
    ok: bool

    def problem(self) -> str:
        if self.ok:
            return ""
        parts = []
        if self.body is not None and self.clearance_m is not None:
            parts.append(f"{self.body} {self.clearance_m * 1e3:.1f} mm from {self.obstacle}")
        if self.min_limit_margin_rad < 0.0:
            parts.append("a joint at its limit")
        if not self.max_task_error <= 1e9:
            parts.append("IK failed")
        elif self.max_task_error > 0:
            parts.append(f"task error {self.max_task_error:.3f}")
        return ", ".join(parts)


def candidate_changes(config: ParameterOptimizationConfig, step: Footstep,
                      default_swing_height_m: float
                      ) -> list[tuple[float, float | None, float, float]]:
    """The variants of ``step``'s swing parameters to try, as (swing height [m], apex share
    or None for the pattern's, hold share, step time [s]), the planned one first, then by
    the size of the change: step time additions outermost, then swing height additions,
    then the shapes (each apex share without a hold, then each hold share around the
    swing's middle); swing heights above max_swing_height_m are left out."""
    h0 = default_swing_height_m if step.swing_height_m is None else step.swing_height_m
    out = [(h0, step.swing_apex_share, step.swing_hold_share, step.step_time_s)]
    shapes = ([(a, 0.0) for a in config.apex_shares]
              + [(DEFAULT_APEX_SHARE, float(hold)) for hold in config.hold_shares])
    for dt in config.step_time_additions_s:
        for dh in [0.0] + list(config.swing_height_additions_m):
            h = h0 + dh
            if h > config.max_swing_height_m + 1e-12:
                continue
            for a, hold in shapes:
                c = (h, a, hold, step.step_time_s + dt)
                if all(abs(c[0] - o[0]) > 1e-9
                       or (c[1] or DEFAULT_APEX_SHARE) != (o[1] or DEFAULT_APEX_SHARE)
                       or c[2] != o[2] or abs(c[3] - o[3]) > 1e-9 for o in out):
                    out.append(c)
    return out


@dataclass
class ParameterOptimizer:
    """The A*-thread's parameter optimization (see the module docstring).

    environment: E (the checker is rebuilt when its version changes: E comes as copies of
    one model, known_environment's, whose version counts its changes). ik_config: local
    control's IK configuration (the same IK code and gains). q_start: the configuration
    the first check starts from (31 positions). records: one dict per optimized step, in
    order (for the report): the step's global index, time, foot, the planned variant's
    check and, if changed, the variant walked and its check, or ``rejected``.
    """

    environment: EnvironmentModel
    ik_config: VelocityIKConfig
    q_start: np.ndarray
    config: ParameterOptimizationConfig = field(default_factory=ParameterOptimizationConfig)
    records: list[dict] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.config.validate()
        #: Wall time of each step's optimization [s] (every step, changed or not).
        self.times_s: list[float] = []
        self._checker = None
        self._ik = VelocityIK(self.ik_config)
        self._ik.reset(np.asarray(self.q_start, dtype=float))
        self._q_warm = self._ik.q_d.copy()

    @property
    def checker(self) -> SwingCollisionChecker:
        if self._checker is None or self._checker.version != self.environment.version:
            self._checker = SwingCollisionChecker(self.environment, self.config.query_distance_m)
        return self._checker

    def check(self, motion, k: int = 0) -> tuple[StepCheck, np.ndarray]:
        """Check step ``k`` of ``motion`` (an IdealMotion) from the warm configuration:
        (the StepCheck, the IK's configuration at its touch-down)."""
        cfg = self.config
        ik = self._ik
        ik.reset(self._q_warm)
        t0 = float(motion.step_start_times_s[k])
        t_end = float(motion.step_end_times_s[k])
        t_lift = t0 + motion.params.double_support_ratio * motion.params.steps[k].step_time_s
        if cfg.settle_iterations:
            settle(ik, static_target(motion.sample(t0)), cfg.settle_iterations - 1, cfg.ik_dt_s)
        checker = self.checker
        best = (math.inf, None, None, None)
        margin, err = math.inf, 0.0
        n = max(1, int(math.ceil((t_end - t0) / cfg.ik_dt_s)))
        for i in range(1, n + 1):
            t = min(t0 + i * cfg.ik_dt_s, t_end)
            ik.step(motion.sample(t), cfg.ik_dt_s)
            d = ik.diagnostics
            if d.held:
                err = math.inf
                break
            margin = min(margin, d.min_limit_margin_rad)
            err = max(err, float(np.max(np.abs(d.task_error))))
            if t >= t_lift and (i % cfg.query_every == 0 or i == n):
                c, body, name = checker.clearance(ik.q_d)
                if c < best[0]:
                    best = (c, body, name, t)
        trackable = margin >= 0.0 and err <= cfg.max_tracking_error_m
        check = StepCheck(float(best[0]) if best[1] is not None else None, best[1], best[2],
                          best[3], float(margin), float(err), bool(trackable),
                          bool(trackable and best[0] >= cfg.min_clearance_m))
        return check, ik.q_d.copy()

    def optimize(self, params: WalkingParameters, plan, global_index: int, t_s: float,
                 excluded=()):
        """The first step of ``params`` checked and, if needed, changed: ``plan(params)``
        gives the IdealMotion of candidate parameters. Returns (params, motion, accepted):
        the first variant that passes, or (not accepted) the trackable one with the
        largest clearance. Records what changed; ``excluded``: the footholds (x, y, yaw)
        rejected before, that the step planner replaced with this one (recorded)."""
        if not params.steps:
            return params, plan(params), True
        t_wall = time.perf_counter()
        try:
            return self._optimize(params, plan, global_index, t_s, excluded)
        finally:
            self.times_s.append(time.perf_counter() - t_wall)

    def summary(self) -> dict:
        """The report's ``parameter_optimization``: steps checked, changed and rejected, the
        wall time per step [ms] and the records."""
        t = np.asarray(self.times_s) * 1e3
        return {"steps_checked": len(self.times_s),
                "steps_changed": sum("changed" in r for r in self.records),
                "steps_rejected": sum(bool(r.get("rejected")) for r in self.records),
                "steps_below_margin": sum(bool(r.get("below_margin")) for r in self.records),
                "time_ms": {"avg": float(t.mean()), "max": float(t.max())} if t.size else None,
                "min_clearance_m": self.config.min_clearance_m,
                "records": list(self.records)}

    def _optimize(self, params: WalkingParameters, plan, global_index: int, t_s: float,
                  excluded):
        step = params.steps[0]
        record = {"step": int(global_index), "t_s": float(t_s), "foot": step.foot,
                  "foothold": [step.x_m, step.y_m, step.yaw_rad]}
        if excluded:
            record["instead_of"] = [list(e) for e in excluded]
        tried = []
        planned_lift = params.heel_lift_rad if step.heel_lift_rad is None else step.heel_lift_rad
        extra_lift = math.radians(self.config.heel_lift_deg)
        for h, apex, hold, T in candidate_changes(self.config, step, params.swing_height_m):
            lifts = [planned_lift] + ([extra_lift] if extra_lift > planned_lift else [])
            for lift in lifts:
                variant = _with_swing(step, h, apex, hold, T, params.swing_height_m,
                                      lift if lift != planned_lift else None)
                p = replace(params, steps=(variant,) + tuple(params.steps[1:]))
                try:
                    motion = plan(p)
                except ValueError as err:
                    _log.info("step %d variant (%.3f m, apex %s, hold %.2f, %.2f s, heel lift "
                              "%.2f rad) not planned: %s", global_index, h, apex, hold, T, lift,
                              err)
                    continue
                check, q_end = self.check(motion, 0)
                tried.append((check, p, motion, q_end, (h, apex, hold, T, lift)))
                if check.ok or check.trackable:
                    break  # the heel lift only for a variant the IK cannot track
            if tried and tried[-1][0].ok:
                break
        if not tried:
            return params, plan(params), False
        planned = tried[0][0]
        record["planned"] = asdict(planned)
        chosen = tried[-1] if tried[-1][0].ok else max(tried, key=lambda v: _fallback_rank(v[0]))
        check, p, motion, q_end, (h, apex, hold, T, lift) = chosen
        self._q_warm = q_end
        accepted = check.ok
        if not accepted and check.trackable and (
                check.clearance_m is None
                or check.clearance_m >= self.config.reject_clearance_m):
            accepted = True  # no variant keeps the full margin; this one does not touch
            record["below_margin"] = True
        record["variants"] = [
            {"swing_height_m": v[4][0], "swing_apex_share": v[4][1],
             "swing_hold_share": v[4][2], "step_time_s": v[4][3], "heel_lift_rad": v[4][4],
             **asdict(v[0])}
            for v in tried]
        if chosen is not tried[0]:
            record["changed"] = {"swing_height_m": [tried[0][4][0], h],
                                 "swing_apex_share": [tried[0][4][1], apex],
                                 "swing_hold_share": [tried[0][4][2], hold],
                                 "step_time_s": [tried[0][4][3], T],
                                 "heel_lift_rad": [tried[0][4][4], lift]}
            record["walked"] = asdict(check)
            _log.info("t=%.3f s: step %d (%s) %s; walked with swing %.3f m, apex %s, hold "
                      "%.2f, %.2f s, heel lift %.2f rad: %s", t_s, global_index, step.foot,
                      planned.problem(), h, apex, hold, T, lift,
                      "passes" if accepted else check.problem())
        if not accepted:
            record["rejected"] = True
        if not planned.ok or not accepted or excluded:
            self.records.append(record)
        return p, motion, accepted


def _fallback_rank(c: StepCheck) -> tuple:
    """Of variants none of which passes: trackable ones first, then by clearance."""
    return (c.trackable, -math.inf if c.clearance_m is None else c.clearance_m)


def static_target(sample):
    """The sample with zero velocities (a static target to settle on)."""
    z = np.zeros(3)
    return replace(sample, v_WCoM=z, w_WB=z,
                   feet={s: replace(f, v_WS=z, w_WS=z) for s, f in sample.feet.items()})


def _with_swing(step: Footstep, h: float, apex: float | None, hold: float, T: float,
                default_h: float, heel_lift_rad: float | None = None) -> Footstep:
    """``step`` with these swing parameters (a heel lift only where given)."""
    changes = {"step_time_s": float(T), "swing_hold_share": float(hold)}
    if heel_lift_rad is not None:
        changes["heel_lift_rad"] = float(heel_lift_rad)
    h0 = default_h if step.swing_height_m is None else step.swing_height_m
    if abs(h - h0) > 1e-12 or step.swing_height_m is not None:
        changes["swing_height_m"] = float(h)
    if apex != step.swing_apex_share:
        changes["swing_apex_share"] = apex
    return replace(step, **changes)
