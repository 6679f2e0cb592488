"""Solve time and path quality of the global path (lola.planning.global_path) over random
fields of tall boxes.

    python experiments/global_path_benchmark.py [--fields 20] [--boxes 10] [--seed 0]
                                                [--solve-time 0.05] [--report F.json]

Each field: ``--boxes`` boxes (sides 0.3-1.0 m, random yaw, 1 m tall) with centres in
x in [1, 7], y in [-2.5, 2.5]; start (0, y0), goal (8, y1), y0, y1 in [-1, 1], both at
least the clearance away from every box. Printed per field and summarised: the wall time
of ``plan_global_path``, the path length over the straight-line length, and over the
shortest path of a visibility graph around the footprints grown by the clearance (the
clearance disc circumscribed by a 32-gon, 0.5 % wider than the disc: the reference is
feasible and at most slightly longer than the true optimum). Wall times include the machine's load (2 cores shared here).
"""

from __future__ import annotations

import argparse
import heapq
import math
from pathlib import Path

import numpy as np

from lola.experiment import write_json
from lola.planning.global_path import GlobalPathConfig, blocking_footprints, plan_global_path
from lola.world.environment import EnvironmentModel, box_obstacle

N_DISC = 32


def grown_polygon(vertices: np.ndarray, clearance_m: float, n: int = N_DISC) -> np.ndarray:
    """Convex polygon (ccw) containing the footprint grown by clearance_m: the hull of the
    vertices plus a circumscribed n-gon of radius clearance_m."""
    angles = (np.arange(n) + 0.5) * 2.0 * math.pi / n
    r = clearance_m / math.cos(math.pi / n)
    disc = r * np.column_stack([np.cos(angles), np.sin(angles)])
    return convex_hull((vertices[:, None, :] + disc[None]).reshape(-1, 2))


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Andrew's monotone chain, counter-clockwise."""
    pts = sorted(map(tuple, points))

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    upper: list = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 1e-15:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 1e-15:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def halfplanes(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit outward normals A and offsets b of a ccw polygon: inside is A x <= b."""
    edges = np.roll(vertices, -1, axis=0) - vertices
    A = np.column_stack([edges[:, 1], -edges[:, 0]])
    A /= np.linalg.norm(A, axis=1)[:, None]
    return A, np.einsum("ij,ij->i", A, vertices)


def through_interior(P: np.ndarray, Q: np.ndarray, polygons, eps: float = 1e-9) -> np.ndarray:
    """(k,) whether segment P[k]-Q[k] runs through the interior of some polygon
    (Cyrus-Beck clipping against A x <= b - eps)."""
    blocked = np.zeros(len(P), dtype=bool)
    D = Q - P
    for A, b in polygons:
        num = (b - eps)[None, :] - P @ A.T
        den = D @ A.T
        with np.errstate(divide="ignore", invalid="ignore"):
            t = num / den
        t_in = np.maximum(0.0, np.max(np.where(den < 0, t, -np.inf), axis=1))
        t_out = np.minimum(1.0, np.min(np.where(den > 0, t, np.inf), axis=1))
        outside_parallel = np.any((den == 0) & (num < 0), axis=1)
        blocked |= ~outside_parallel & (t_out - t_in > 1e-9)
    return blocked


def visibility_shortest_m(start, goal, footprints, clearance_m: float) -> float:
    """Shortest start-goal length [m] in the visibility graph of the grown footprints."""
    grown = [grown_polygon(np.asarray(v, float), clearance_m) for v in footprints]
    polygons = [halfplanes(g) for g in grown]
    nodes = [np.asarray(start, float), np.asarray(goal, float)]
    for g in grown:
        for p in g:
            if not any(np.all(A @ p <= b - 1e-9) for A, b in polygons):
                nodes.append(p)
    N = np.array(nodes)
    i, j = np.triu_indices(len(N), 1)
    free = ~through_interior(N[i], N[j], polygons)
    adjacent: list[list[tuple[int, float]]] = [[] for _ in range(len(N))]
    for a, b in zip(i[free], j[free]):
        w = float(np.hypot(*(N[a] - N[b])))
        adjacent[a].append((b, w))
        adjacent[b].append((a, w))
    dist = [math.inf] * len(N)
    dist[0] = 0.0
    queue = [(0.0, 0)]
    while queue:
        d, u = heapq.heappop(queue)
        if u == 1:
            return d
        if d > dist[u]:
            continue
        for v, w in adjacent[u]:
            if d + w < dist[v]:
                dist[v] = d + w
                heapq.heappush(queue, (dist[v], v))
    return math.inf


def random_field(rng: np.random.Generator, n_boxes: int, cfg: GlobalPathConfig):
    """(environment, start, goal) with start and goal clear of every box."""
    while True:
        env = EnvironmentModel()
        for k in range(n_boxes):
            center = [rng.uniform(1.0, 7.0), rng.uniform(-2.5, 2.5), 0.5]
            size = [rng.uniform(0.3, 1.0), rng.uniform(0.3, 1.0), 1.0]
            env.add_obstacle(box_obstacle(f"box{k}", center, size, rng.uniform(-math.pi, math.pi)))
        start = np.array([0.0, rng.uniform(-1.0, 1.0)])
        goal = np.array([8.0, rng.uniform(-1.0, 1.0)])
        probe = plan_global_path(env, start, start, cfg), plan_global_path(env, goal, goal, cfg)
        if all(p.solved for p in probe):
            return env, start, goal


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fields", type=int, default=20)
    parser.add_argument("--boxes", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--solve-time", type=float, default=GlobalPathConfig.solve_time_s)
    parser.add_argument("--report", type=Path,
                        help="write the per-field results and the summary as JSON")
    args = parser.parse_args(argv)
    cfg = GlobalPathConfig(solve_time_s=args.solve_time)
    rng = np.random.default_rng(args.seed)
    plan_global_path(EnvironmentModel([box_obstacle("warm", [1, 0, 0.5], [0.5, 0.5, 1])]),
                     [0, 0], [2, 0], cfg)  # numba caches and OMPL loaded before timing
    times, vs_straight, vs_optimum, solved, fields = [], [], [], 0, []
    for k in range(args.fields):
        env, start, goal = random_field(rng, args.boxes, cfg)
        r = plan_global_path(env, start, goal, cfg)
        times.append(r.solve_time_s)
        straight = float(np.hypot(*(goal - start)))
        footprints = [p.vertices for _, p in blocking_footprints(env, cfg.max_step_over_height_m)]
        optimum = visibility_shortest_m(start, goal, footprints, cfg.clearance_m)
        if r.solved:
            solved += 1
            vs_straight.append(r.length_m / straight)
            vs_optimum.append(r.length_m / optimum)
        fields.append({"field": k, "solved": r.solved, "reason": r.reason,
                       "solve_time_s": r.solve_time_s, "length_m": r.length_m if r.solved else None,
                       "straight_m": straight, "optimum_m": optimum,
                       "min_clearance_m": r.min_clearance_m if r.solved else None,
                       "points": len(r.points_xy)})
        print(f"field {k:2d}: {'solved' if r.solved else 'not solved':10s} "
              f"{r.solve_time_s * 1e3:6.1f} ms, length {r.length_m:6.3f} m, straight "
              f"{straight:6.3f} m, optimum {optimum:6.3f} m, {len(r.points_xy)} points "
              f"{r.reason}")
    t = np.array(times) * 1e3
    print(f"solved {solved}/{args.fields}; solve time mean {t.mean():.1f} ms, max {t.max():.1f} ms "
          f"(budget {cfg.solve_time_s * 1e3:.0f} ms)")
    if solved:
        print(f"length / straight line: mean {np.mean(vs_straight):.3f}, max "
              f"{np.max(vs_straight):.3f}; length / optimum: mean {np.mean(vs_optimum):.4f}, "
              f"max {np.max(vs_optimum):.4f}")
    summary = {"fields": args.fields, "boxes": args.boxes, "seed": args.seed,
               "solve_time_budget_s": cfg.solve_time_s, "clearance_m": cfg.clearance_m,
               "solved": solved, "solve_time_mean_s": float(t.mean() / 1e3),
               "solve_time_max_s": float(t.max() / 1e3),
               "length_over_straight_mean": float(np.mean(vs_straight)) if solved else None,
               "length_over_optimum_mean": float(np.mean(vs_optimum)) if solved else None,
               "length_over_optimum_max": float(np.max(vs_optimum)) if solved else None}
    if args.report is not None:
        write_json(args.report, {"summary": summary, "per_field": fields})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
