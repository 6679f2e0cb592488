"""The A* step planner's search loop in numba (:mod:`lola.planning.step_planner`): one call
runs the whole search of :meth:`lola.planning.step_planner.StepSearch.run_reference`
(the Python loop, which stays the reference) on arrays.

Nodes live in two arrays (floats: pose, cost, step time and swing height, the child
values; integers: side, parent, depth, lattice step, key, flags), the open list is a
binary heap ordered by (value, -cost, insertion counter) as the reference's ``heapq``
tuples, and the closed set is an open-addressing hash table from a node's key (its
snapped foothold, yaw in 0.01 deg and goal flag, its parent's, and the depth) to the
least cost found for it. The goal footprint step's kinematic check is
:func:`step_is_valid`, the compiled :func:`lola.planning.step_source.step_violations`.

With ``lazy`` set, an inner child of the exact search (weight 1, with a horizon) is queued
at its plain bound (:func:`lola.planning.step_planner_values.plain_bound`) and takes its
tables' bounds (:func:`lola.planning.step_planner_values.tables_bound`) when it first
comes to the top of the queue, where it is queued again at that value with its counter.
The plain bound is never above the full one, so every node comes to the top with its
full value in the reference's order, and a child whose full value is above a queued
terminal's is dropped then (the reference does not queue it: it would be taken after
that terminal). The only difference is in the closed set: such a child has entered it at
queueing, which bars a later child of the same key and no smaller cost; that child's
value is the same up to rounding, so it too would be taken after the terminal.
"""

from __future__ import annotations

import math
import time

from numba import njit, objmode
import numpy as np

from lola.geometry.polygon import clip_halfplane
from lola.planning.step_planner_kernels import clearance_ok, evaluate_footholds
from lola.planning.step_planner_values import (
    goal_bound, horizon_value, plain_bound, tables_bound)
from lola.planning.step_source import LIMIT_TOL
from lola.planning.types import Footstep
from lola.robot import parameters as lp

__all__ = ["STATUS_BUDGET", "STATUS_EMPTY", "STATUS_TERMINAL", "run_search", "search_kernel",
           "step_is_valid"]

#: search_kernel's outcomes: a goal or horizon node taken from the queue; the time or
#: expansion budget out; the queue empty.
STATUS_TERMINAL, STATUS_BUDGET, STATUS_EMPTY = 0, 1, 2

# float fields of a node
(_X, _Y, _Z, _YAW, _COST, _T, _SWH, _H, _GSTEPS, _PLAIN, _NF) = range(11)
# integer fields of a node
(_SIDE, _ATGOAL, _PARENT, _DEPTH, _STATE, _CHECKED, _J, _TERM, _GOAL, _REFINE, _K0, _K1,
 _K2, _K3, _NI) = range(15)
_KEY = 9  # a key: the node's (ix, iy, iyaw, at_goal), its parent's, the depth (-1: none)


@njit(cache=True)
def step_is_valid(stance_x, stance_y, stance_yaw, stance_left, x, y, yaw, outline,
                  reach_A, reach_B, max_yaw_rad, tol):
    """Whether the foothold (x, y, yaw) of the other foot passes
    :func:`lola.planning.step_source.step_violations` against the stance foot: inside the
    reachable area (``reach_A @ [x, y] <= reach_B`` in the stance sole frame, y toward the
    swing side, within ``tol``), the yaw change at most ``max_yaw_rad`` (+ tol), and the sole
    outlines (``outline``, ccw, sole frame) overlapping by at most 1e-8 m^2."""
    c, s = math.cos(stance_yaw), math.sin(stance_yaw)
    dx, dy = x - stance_x, y - stance_y
    xs = c * dx + s * dy
    ys = -s * dx + c * dy
    dyaw = (yaw - stance_yaw + math.pi) % (2.0 * math.pi) - math.pi
    if stance_left:
        ys, dyaw = -ys, -dyaw
    for i in range(reach_A.shape[0]):
        if reach_A[i, 0] * xs + reach_A[i, 1] * ys - reach_B[i] > tol:
            return False
    if abs(dyaw) > max_yaw_rad + tol:
        return False
    n = outline.shape[0]
    cap = 2 * n + 2
    a = np.empty((cap, 2))
    b = np.empty((cap, 2))
    cf, sf = math.cos(yaw), math.sin(yaw)
    for k in range(n):
        a[k, 0] = stance_x + c * outline[k, 0] - s * outline[k, 1]
        a[k, 1] = stance_y + s * outline[k, 0] + c * outline[k, 1]
    m = n
    for k in range(n):  # the stance outline clipped by the foothold's edges
        k1 = (k + 1) % n
        px = x + cf * outline[k, 0] - sf * outline[k, 1]
        py = y + sf * outline[k, 0] + cf * outline[k, 1]
        qx = x + cf * outline[k1, 0] - sf * outline[k1, 1]
        qy = y + sf * outline[k1, 0] + cf * outline[k1, 1]
        ex, ey = qx - px, qy - py
        L = math.sqrt(ex * ex + ey * ey)
        ax, ay = ey / L, -ex / L
        m = clip_halfplane(a, m, ax, ay, ax * px + ay * py, b)
        a, b = b, a
        if m == 0:
            break
    if m < 3:
        return True
    area = 0.0
    for k in range(m):
        k1 = k + 1 if k + 1 < m else 0
        area += a[k, 0] * a[k1, 1] - a[k1, 0] * a[k, 1]
    return not 0.5 * area > 1e-8


@njit(cache=True)
def _grow_f(a, rows):
    out = np.empty((rows, a.shape[1]))
    out[:a.shape[0]] = a
    return out


@njit(cache=True)
def _grow_i(a, rows):
    out = np.empty((rows, a.shape[1]), dtype=np.int64)
    out[:a.shape[0]] = a
    return out


@njit(cache=True, inline="always")
def _hash(key):
    h = np.uint64(0x9E3779B97F4A7C15)
    for v in key:  # each component mixed in (splitmix64's finalizer)
        h = h ^ np.uint64(v)
        h = (h ^ (h >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        h = (h ^ (h >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        h = h ^ (h >> np.uint64(31))
    return np.int64(h >> np.uint64(1))


@njit(cache=True)
def _find(table, skeys, key):
    """(slot, state) of ``key`` in the hash table (state -1: absent, slot free)."""
    mask = table.shape[0] - 1
    slot = _hash(key) & mask
    while True:
        s = table[slot]
        if s < 0:
            return slot, -1
        same = True
        for q in range(_KEY):
            if skeys[s, q] != key[q]:
                same = False
                break
        if same:
            return slot, s
        slot = (slot + 1) & mask


@njit(cache=True)
def _rehash(skeys, n_states, size):
    table = np.full(size, -1, dtype=np.int64)
    mask = size - 1
    for s in range(n_states):
        slot = _hash(skeys[s]) & mask
        while table[slot] >= 0:
            slot = (slot + 1) & mask
        table[slot] = s
    return table


@njit(cache=True, inline="always")
def _less(hf, hi, a, b):
    if hf[a, 0] != hf[b, 0]:
        return hf[a, 0] < hf[b, 0]
    if hf[a, 1] != hf[b, 1]:
        return hf[a, 1] < hf[b, 1]
    return hi[a, 0] < hi[b, 0]


@njit(cache=True)
def _swap(hf, hi, a, b):
    for q in range(2):
        hf[a, q], hf[b, q] = hf[b, q], hf[a, q]
        hi[a, q], hi[b, q] = hi[b, q], hi[a, q]


@njit(cache=True)
def _push(hf, hi, size, f, neg_g, counter, node):
    hf[size, 0], hf[size, 1] = f, neg_g
    hi[size, 0], hi[size, 1] = counter, node
    i = size
    while i > 0:
        p = (i - 1) >> 1
        if _less(hf, hi, i, p):
            _swap(hf, hi, i, p)
            i = p
        else:
            break
    return size + 1


@njit(cache=True)
def _pop(hf, hi, size):
    """Moves the least entry to row ``size - 1``; returns the new size."""
    last = size - 1
    _swap(hf, hi, 0, last)
    i = 0
    while True:
        a, b = 2 * i + 1, 2 * i + 2
        m = i
        if a < last and _less(hf, hi, a, m):
            m = a
        if b < last and _less(hf, hi, b, m):
            m = b
        if m == i:
            break
        _swap(hf, hi, i, m)
        i = m
    return last


@njit(cache=True)
def _excluded(x, y, yaw, excluded, tol_m, tol_rad):
    """lola.planning.step_planner_lattice.matching_footholds of one foothold."""
    for e in range(excluded.shape[0]):
        d = math.hypot(x - excluded[e, 0], y - excluded[e, 1])
        dyaw = abs((yaw - excluded[e, 2] + np.pi) % (2 * np.pi) - np.pi)
        if d <= tol_m and dyaw <= tol_rad:
            return True
    return False


@njit(cache=True)
def _clock():
    """time.perf_counter() [s]."""
    with objmode(now="float64"):
        now = time.perf_counter()
    return now


@njit(cache=True)
def _start_nodes(nf, ni, root_pose, root_left, root_at_goal, swing_pose, swing_at_goal, g_m):
    """Node 0: the swing foot, node 1: the stance foot (the root)."""
    for q in range(4):
        nf[0, q] = swing_pose[q]
        nf[1, q] = root_pose[q]
    for nd in range(2):
        nf[nd, _COST] = 0.0
        nf[nd, _T] = 0.0
        nf[nd, _SWH] = np.nan
        ni[nd, _CHECKED] = 1
        ni[nd, _STATE] = -1
    ni[0, _SIDE], ni[1, _SIDE] = 1 - root_left, root_left
    ni[0, _ATGOAL], ni[1, _ATGOAL] = swing_at_goal, root_at_goal
    ni[0, _PARENT], ni[1, _PARENT] = -1, 0
    ni[0, _DEPTH], ni[1, _DEPTH] = -1, 0
    root = 1
    ni[root, _K0] = np.int64(np.rint(root_pose[0] / g_m))
    ni[root, _K1] = np.int64(np.rint(root_pose[1] / g_m))
    ni[root, _K2] = np.int64(np.rint(root_pose[3] * (180.0 / math.pi) * 100.0))
    ni[root, _K3] = root_at_goal


@njit(cache=True)
def _refined_value(n, nf, ni, horizon, C, goal_arr, lattice, use_gains, W, levels, slack,
                   dyaw_samples, abs_dyaw, use_heading, A, wx, wy, psi_rad, q_lo, q_hi):
    """The value of node n with its tables' bounds (a lazily queued child)."""
    p = ni[n, _PARENT]
    left = horizon - ni[n, _DEPTH]
    v = tables_bound(C, goal_arr, lattice, use_gains, W, levels, slack, dyaw_samples,
                     abs_dyaw, use_heading, A, wx, wy, psi_rad, q_lo, q_hi,
                     nf[n, _X], nf[n, _Y], nf[n, _YAW], ni[n, _SIDE], ni[n, _J],
                     nf[p, _X], nf[p, _Y], left, nf[n, _H], nf[n, _PLAIN])
    if nf[n, _GSTEPS] <= left:
        v = min(nf[n, _H], v)
    f = nf[n, _COST] + v
    return f


@njit(cache=True)
def _candidates(n, root, nf, ni, lattice, lo, hi, g_m, excluded, goal_feet, outline, reach_A,
                reach_B, max_yaw_rad, limit_tol, goal_step_range_m, cand, jl):
    """StepSearch._candidates of node n into cand, jl (lattice step, -1: the goal
    footprint); returns their count."""
    k = lattice.shape[0]
    px, py, pyaw = nf[n, _X], nf[n, _Y], nf[n, _YAW]
    swing_side = 1 - ni[n, _SIDE]
    tol_yaw = math.radians(0.5)
    sign = 1.0 if swing_side == 1 else -1.0
    cc, ss = math.cos(pyaw), math.sin(pyaw)
    m = 0
    if not (ni[n, _ATGOAL] and n != root):
        for j in range(k):
            ys = sign * lattice[j, 1]
            x = px + cc * lattice[j, 0] - ss * ys
            y = py + ss * lattice[j, 0] + cc * ys
            yaw = pyaw + sign * lattice[j, 2]
            x = np.rint(x / g_m) * g_m
            y = np.rint(y / g_m) * g_m
            if not (x >= lo[0] and y >= lo[1] and x <= hi[0] and y <= hi[1]):
                continue
            if n == root and _excluded(x, y, yaw, excluded, 0.5 * g_m, tol_yaw):
                continue
            cand[m, 0], cand[m, 1], cand[m, 2] = x, y, yaw
            jl[m] = j
            m += 1
    gx, gy, gyaw = goal_feet[swing_side, 0], goal_feet[swing_side, 1], \
        goal_feet[swing_side, 3]
    if math.hypot(gx - px, gy - py) < goal_step_range_m:
        if step_is_valid(px, py, pyaw, ni[n, _SIDE] == 1, gx, gy, gyaw, outline, reach_A,
                         reach_B, max_yaw_rad, limit_tol) and not (
                n == root and _excluded(gx, gy, gyaw, excluded, 0.5 * g_m, tol_yaw)):
            cand[m, 0], cand[m, 1], cand[m, 2] = gx, gy, gyaw
            jl[m] = -1
            m += 1
    return m


@njit(cache=True)
def _steps_to(end, root, nf, ni):
    """The steps (m, 7) from the root to node ``end`` (see search_kernel)."""
    count = 0
    e = end
    while e != root and ni[e, _DEPTH] > 0:
        count += 1
        e = ni[e, _PARENT]
    steps = np.empty((count, 7))
    e = end
    for q in range(count - 1, -1, -1):
        steps[q, 0] = ni[e, _SIDE]
        steps[q, 1], steps[q, 2], steps[q, 3], steps[q, 4] = \
            nf[e, _X], nf[e, _Y], nf[e, _Z], nf[e, _YAW]
        steps[q, 5], steps[q, 6] = nf[e, _T], nf[e, _SWH]
        e = ni[e, _PARENT]
    return steps


@njit(cache=True)
def _grown(nf, ni, heap_f, heap_i, skeys, sg, table, n_nodes, size, n_states, k):
    """The arrays, doubled where one more expansion may not fit."""
    if n_nodes + k + 2 > nf.shape[0]:
        nf = _grow_f(nf, 2 * nf.shape[0])
        ni = _grow_i(ni, 2 * ni.shape[0])
    if size + 2 * (k + 2) > heap_f.shape[0]:
        heap_f = _grow_f(heap_f, 2 * heap_f.shape[0])
        heap_i = _grow_i(heap_i, 2 * heap_i.shape[0])
    if n_states + k + 2 > skeys.shape[0]:
        skeys = _grow_i(skeys, 2 * skeys.shape[0])
        sg2 = np.empty(2 * sg.shape[0])
        sg2[:n_states] = sg[:n_states]
        sg = sg2
        table = _rehash(skeys, n_states, 2 * skeys.shape[0])
    return nf, ni, heap_f, heap_i, skeys, sg, table


@njit(cache=True)
def _valid_children(n, p, m, cand, nf, ni, horizon, goal_feet, outline, foot_lines, P, kind,
                    rad, cen, bnd, extra, obs_v, obs_off, obs_top, surf_v, surf_off,
                    surf_plane, params, goal_match_tol_m, stance, old, foothold, kept,
                    at_goal, goal):
    """The valid children of node n among cand[:m] (StepSearch._expand): kept[:nk] their
    rows, at_goal and goal their flags; returns (nk, the candidates, z, swing height, step
    time, cost)."""
    swing_side = 1 - ni[n, _SIDE]
    cm = cand[:m].copy()
    valid = np.zeros(m, dtype=np.bool_)
    z, sw, tt, cost, clr = np.empty(m), np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    depth = ni[n, _DEPTH] + 1
    terminal_depth = horizon >= 0 and depth >= horizon
    for q in range(4):
        stance[q] = nf[n, q]
        old[q] = nf[p, q]
    side_sign = 1.0 if swing_side == 1 else -1.0
    evaluate_footholds(cm, stance, old, side_sign, outline, foot_lines, P, kind, rad, cen,
                       bnd, extra, obs_v, obs_off, obs_top, surf_v, surf_off, surf_plane,
                       params, valid, z, sw, tt, cost, clr, False, terminal_depth)
    gxy0, gxy1 = goal_feet[swing_side, 0], goal_feet[swing_side, 1]
    nk = 0
    for i in range(m):
        if not valid[i]:
            continue
        ag = math.hypot(cm[i, 0] - gxy0, cm[i, 1] - gxy1) < goal_match_tol_m
        gl = ag and ni[n, _ATGOAL] != 0
        if gl and not terminal_depth:
            foothold[0], foothold[1], foothold[2], foothold[3] = \
                cm[i, 0], cm[i, 1], z[i], cm[i, 2]
            if not clearance_ok(foothold, stance, side_sign, foot_lines, P, kind, rad,
                                cen, bnd, extra, params):
                continue
        kept[nk] = i
        at_goal[nk] = ag
        goal[nk] = gl
        nk += 1
    return nk, cm, z, sw, tt, cost


@njit(cache=True)
def _best_partial(n, p, nf, ni, C, goal_arr, best_v, best_n, terminal_depth, nk, kept, cm, z,
                  stance, side_sign, foothold, foot_lines, P, kind, rad, cen, bnd, extra,
                  params):
    """(value, node) of the best partial sequence after expanding node n (not the root): n's
    cost plus its horizon value if below best_v and a child of n keeps R_A*'s margin."""
    px, py, pyaw = nf[n, _X], nf[n, _Y], nf[n, _YAW]
    # a partial sequence ends only where the search could go on (no dead end)
    h, _ = goal_bound(C, goal_arr, px, py, pyaw, ni[n, _SIDE], nf[p, _X], nf[p, _Y],
                      nf[p, _YAW])
    partial = nf[n, _COST] + horizon_value(C, px, py, pyaw, nf[p, _X], nf[p, _Y], nf[p, _YAW],
                                           h)
    if partial < best_v or (partial == best_v and n < best_n):
        clear = terminal_depth
        a = 0
        while not clear and a < nk:
            i = kept[a]
            foothold[0], foothold[1], foothold[2], foothold[3] = \
                cm[i, 0], cm[i, 1], z[i], cm[i, 2]
            clear = clearance_ok(foothold, stance, side_sign, foot_lines, P, kind, rad, cen,
                                 bnd, extra, params)
            a += 1
        if clear:
            best_v, best_n = partial, n
    return best_v, best_n


@njit(cache=True)
def _queue_children(n, nk, kept, cm, z, sw, tt, cost, jl, at_goal, goal, depth, terminal_depth,
                    nf, ni, heap_f, heap_i, skeys, sg, table, size, n_nodes, n_states,
                    counter, upper, horizon, use_h, weight, lazy, g_m, C, goal_arr, lattice,
                    lattice_far, use_gains, W, levels, slack, dyaw_samples, abs_dyaw,
                    use_heading, A, wx, wy, psi_rad, q_lo, q_hi, key, fv, gv, term, hv, gs,
                    pv, refine):
    """Value the valid children of node n, and queue those no dearer than a queued terminal
    that the closed set lets in (StepSearch._expand); returns (size, n_nodes, n_states,
    counter, upper, table)."""
    px, py, pyaw = nf[n, _X], nf[n, _Y], nf[n, _YAW]
    swing_side = 1 - ni[n, _SIDE]
    # the children's values
    steps_left = horizon - depth if horizon >= 0 else 0
    t_min = np.inf
    # terminal children first: the least value of those queued bounds the others
    for a in range(nk):
        i = kept[a]
        gv[a] = nf[n, _COST] + cost[i]
        term[a] = terminal_depth or goal[a]
        refine[a] = False
        if terminal_depth:
            x, y, yaw = cm[i, 0], cm[i, 1], cm[i, 2]
            h, st = goal_bound(C, goal_arr, x, y, yaw, swing_side, px, py, pyaw)
            val = horizon_value(C, x, y, yaw, px, py, pyaw, h)
            fv[a] = gv[a] + (0.0 if goal[a] else val)
        elif goal[a]:
            fv[a] = gv[a] + 0.0
        if term[a] and fv[a] <= upper:
            t_min = min(t_min, fv[a])
    upper_old = upper
    upper = min(upper, t_min)
    key[8] = depth if horizon >= 0 else -1
    key[4], key[5], key[6], key[7] = ni[n, _K0], ni[n, _K1], ni[n, _K2], ni[n, _K3]
    for a in range(nk):
        if term[a] and not fv[a] <= upper_old:
            continue
        i = kept[a]
        x, y, yaw = cm[i, 0], cm[i, 1], cm[i, 2]
        key[0] = np.int64(np.rint(x / g_m))
        key[1] = np.int64(np.rint(y / g_m))
        key[2] = np.int64(np.rint(yaw * (180.0 / math.pi) * 100.0))
        key[3] = at_goal[a]
        slot, s = _find(table, skeys, key)
        if s >= 0 and sg[s] <= gv[a] + 1e-12:
            continue
        if not term[a]:
            # an inner child's value (only for one the closed set lets in)
            g = gv[a]
            h, st = goal_bound(C, goal_arr, x, y, yaw, swing_side, px, py, pyaw)
            hv[a], gs[a] = h, st
            if horizon < 0:
                bound = h
            else:
                val = plain_bound(C, goal_arr, lattice_far, x, y, yaw, swing_side, px,
                                  py, steps_left)
                pv[a] = val
                if use_gains or use_heading:
                    if lazy and use_h:
                        refine[a] = True
                    else:
                        val = tables_bound(C, goal_arr, lattice, use_gains, W, levels,
                                           slack, dyaw_samples, abs_dyaw, use_heading, A,
                                           wx, wy, psi_rad, q_lo, q_hi, x, y, yaw,
                                           swing_side, jl[i], px, py, steps_left, h, val)
                bound = min(h, val) if st <= steps_left else val
            if not use_h:
                bound = 0.0
            elif weight > 1.0:
                bound = weight * max(bound, horizon_value(C, x, y, yaw, px, py, pyaw, h))
            fv[a] = g + bound
            if not fv[a] <= upper_old:
                continue
        if s < 0:
            s = n_states
            n_states += 1
            skeys[s] = key
            table[slot] = s
            if 2 * n_states > table.shape[0]:
                table = _rehash(skeys, n_states, 2 * table.shape[0])
        sg[s] = gv[a]
        c = n_nodes
        n_nodes += 1
        nf[c, _X], nf[c, _Y], nf[c, _Z], nf[c, _YAW] = x, y, z[i], yaw
        nf[c, _COST] = gv[a]
        nf[c, _T], nf[c, _SWH] = tt[i], sw[i]
        nf[c, _H], nf[c, _GSTEPS], nf[c, _PLAIN] = hv[a], gs[a], pv[a]
        ni[c, _SIDE], ni[c, _ATGOAL], ni[c, _PARENT] = swing_side, at_goal[a], n
        ni[c, _DEPTH], ni[c, _STATE], ni[c, _J] = depth, s, jl[i]
        ni[c, _CHECKED] = terminal_depth or goal[a]
        ni[c, _TERM], ni[c, _GOAL], ni[c, _REFINE] = term[a], goal[a], refine[a]
        ni[c, _K0], ni[c, _K1], ni[c, _K2], ni[c, _K3] = key[0], key[1], key[2], key[3]
        counter += 1
        size = _push(heap_f, heap_i, size, fv[a], -gv[a], counter, c)
    return size, n_nodes, n_states, counter, upper, table


@njit(cache=True)
def search_kernel(root_pose, root_left, root_at_goal, swing_pose, swing_at_goal, lattice,
                  lattice_far, lo, hi, grid, goal_feet, excluded, outline, foot_lines,
                  P, kind, rad, cen, bnd, extra, obs_v, obs_off, obs_top,
                  surf_v, surf_off, surf_plane, params,
                  C, goal_arr, use_gains, W, levels, slack, dyaw_samples, abs_dyaw,
                  use_heading, A, wx, wy, psi_rad, q_lo, q_hi,
                  horizon, use_h, weight, lazy, max_expanded, t0, budget_s,
                  reach_A, reach_B, max_yaw_rad, limit_tol, goal_step_range_m,
                  goal_match_tol_m):
    """The search of StepSearch.run_reference. root_pose, swing_pose (4,): x, y, z, yaw of
    the stance and the swing foot (root_left: the stance foot is the left one); goal_feet
    (2, 4) the goal footprints (right, left); excluded (e, 3) footholds the first step
    may not take; horizon -1: none; budget_s inf: none (clock: time.perf_counter, from
    t0); lattice_far: the lattice's steps whose positions are vertices of its convex hull
    (the farthest from any point is one of them). The other arrays: those of
    evaluate_footholds and child_values.

    Returns (status, value, reached_goal, expanded, why, steps): why 0 time, 1 expansions
    (STATUS_BUDGET); steps (m, 7) side (1 left), x, y, z, yaw, step time, swing height
    (NaN: the default) of the sequence to the terminal node or the best partial one."""
    k = lattice.shape[0]
    g_m = grid
    nf, ni = np.empty((4096, _NF)), np.zeros((4096, _NI), dtype=np.int64)
    heap_f, heap_i = np.empty((8192, 2)), np.empty((8192, 2), dtype=np.int64)
    skeys, sg = np.empty((4096, _KEY), dtype=np.int64), np.empty(4096)
    table = np.full(8192, -1, dtype=np.int64)
    n_states = 0
    root = 1
    _start_nodes(nf, ni, root_pose, root_left, root_at_goal, swing_pose, swing_at_goal, g_m)
    n_nodes = 2
    size = _push(heap_f, heap_i, 0, 0.0, 0.0, 0, root)
    counter = 0
    upper = np.inf
    best_v, best_n = np.inf, root
    expanded = 0
    status, value, reached, why, end = STATUS_EMPTY, 0.0, False, 0, root
    # work arrays of one expansion
    cand, jl, kept = np.empty((k + 1, 3)), np.empty(k + 1, np.int64), np.empty(k + 1, np.int64)
    stance, old, foothold = np.empty(4), np.empty(4), np.empty(4)
    key = np.empty(_KEY, dtype=np.int64)
    fv, gv, hv, gs, pv = (np.empty(k + 1), np.empty(k + 1), np.empty(k + 1), np.empty(k + 1),
                          np.empty(k + 1))
    term, goal = np.zeros(k + 1, np.bool_), np.zeros(k + 1, np.bool_)
    at_goal, refine = np.zeros(k + 1, np.bool_), np.zeros(k + 1, np.bool_)
    while size > 0:
        size = _pop(heap_f, heap_i, size)
        f, n = heap_f[size, 0], heap_i[size, 1]
        if ni[n, _REFINE]:
            # the tables' bounds of a lazily queued child, then queued again at its value
            ni[n, _REFINE] = 0
            if sg[ni[n, _STATE]] < nf[n, _COST] - 1e-12:
                continue  # a cheaper way to the same pair was found after this one
            f = _refined_value(n, nf, ni, horizon, C, goal_arr, lattice, use_gains, W, levels,
                               slack, dyaw_samples, abs_dyaw, use_heading, A, wx, wy,
                               psi_rad, q_lo, q_hi)
            if f > upper:
                continue
            size = _push(heap_f, heap_i, size, f, heap_f[size, 1], heap_i[size, 0], n)
            continue
        if ni[n, _TERM]:
            status, value, reached, end = STATUS_TERMINAL, f, ni[n, _GOAL] != 0, n
            break
        if n != root and sg[ni[n, _STATE]] < nf[n, _COST] - 1e-12:
            continue  # a cheaper way to the same pair was found after this one
        p = ni[n, _PARENT]
        side_sign_n = 1.0 if ni[n, _SIDE] == 1 else -1.0
        if not ni[n, _CHECKED]:
            ni[n, _CHECKED] = 1
            for q in range(4):
                foothold[q] = nf[n, q]
                stance[q] = nf[p, q]
            if not clearance_ok(foothold, stance, side_sign_n, foot_lines, P, kind, rad, cen,
                                bnd, extra, params):
                sg[ni[n, _STATE]] = -np.inf  # the pair is invalid
                continue
        over_time = budget_s < np.inf and expanded % 4 == 0 and _clock() - t0 > budget_s
        if over_time or expanded >= max_expanded:
            status, why = STATUS_BUDGET, 0 if over_time else 1
            break
        expanded += 1
        # --- the candidates (StepSearch._candidates)
        nf, ni, heap_f, heap_i, skeys, sg, table = _grown(nf, ni, heap_f, heap_i, skeys, sg,
                                                           table, n_nodes, size, n_states, k)
        m = _candidates(n, root, nf, ni, lattice, lo, hi, g_m, excluded, goal_feet, outline,
                        reach_A, reach_B, max_yaw_rad, limit_tol, goal_step_range_m, cand, jl)
        px, py, pyaw = nf[n, _X], nf[n, _Y], nf[n, _YAW]
        swing_side = 1 - ni[n, _SIDE]
        if m == 0:
            continue
        # --- the children (StepSearch._expand)
        depth = ni[n, _DEPTH] + 1
        terminal_depth = horizon >= 0 and depth >= horizon
        side_sign = 1.0 if swing_side == 1 else -1.0
        nk, cm, z, sw, tt, cost = _valid_children(
            n, p, m, cand, nf, ni, horizon, goal_feet, outline, foot_lines, P, kind, rad, cen,
            bnd, extra, obs_v, obs_off, obs_top, surf_v, surf_off, surf_plane, params,
            goal_match_tol_m, stance, old, foothold, kept, at_goal, goal)
        if nk == 0:
            continue
        size, n_nodes, n_states, counter, upper, table = _queue_children(
            n, nk, kept, cm, z, sw, tt, cost, jl, at_goal, goal, depth, terminal_depth, nf, ni,
            heap_f, heap_i, skeys, sg, table, size, n_nodes, n_states, counter, upper, horizon,
            use_h, weight, lazy, g_m, C, goal_arr, lattice, lattice_far, use_gains, W, levels,
            slack, dyaw_samples, abs_dyaw, use_heading, A, wx, wy, psi_rad, q_lo, q_hi, key,
            fv, gv, term, hv, gs, pv, refine)
        if n != root:
            best_v, best_n = _best_partial(n, p, nf, ni, C, goal_arr, best_v, best_n,
                                           terminal_depth, nk, kept, cm, z, stance, side_sign,
                                           foothold, foot_lines, P, kind, rad, cen, bnd,
                                           extra, params)
    if status != STATUS_TERMINAL:
        value, reached, end = best_v, False, best_n
    steps = _steps_to(end, root, nf, ni)
    return status, value, reached, expanded, why, steps


def run_search(search, lazy: bool = True):
    """The FootstepPlan of :func:`search_kernel` on a
    :class:`lola.planning.step_planner.StepSearch` (its root not at the goal)."""
    from lola.planning.step_planner import GOAL_MATCH_TOL_M, GOAL_STEP_RANGE_M, FootstepPlan
    s, cfg, sc, n0 = search, search.cfg, search.scene, search.root
    H = cfg.horizon_steps
    status, value, reached, expanded, why, steps = search_kernel(
        s.pose[n0], s.side[n0] == "left", s.at_goal[n0], s.pose[s.parent[n0]],
        s.at_goal[s.parent[n0]], s.lattice, s.lattice_far, s.lo, s.hi, s.g, s.goal_feet_arr,
        s.excluded_first, s.outline, s.foot_lines, sc.P, sc.kind, sc.rad, sc.cen, sc.bnd,
        s.extra, sc.obs_v, sc.obs_off, sc.obs_top, sc.surf_v, sc.surf_off, sc.surf_plane,
        s.params, s.C, s.goal_arr, s.gains is not None, *s.gains_arrays,
        s.heading is not None, *s.heading_arrays, -1 if H is None else int(H), s.use_h,
        float(cfg.heuristic_weight), lazy, int(cfg.max_expanded_nodes), s.t0,
        math.inf if cfg.time_budget_s is None else float(cfg.time_budget_s),
        lp.REACHABLE_A, lp.REACHABLE_B, lp.MAX_STEP_YAW_RAD, LIMIT_TOL, GOAL_STEP_RANGE_M,
        GOAL_MATCH_TOL_M)
    plan = tuple(Footstep("left" if r[0] else "right", float(r[1]), float(r[2]), float(r[3]),
                          float(r[4]), float(r[5]), None if math.isnan(r[6]) else float(r[6]))
                 for r in steps)
    exhausted, reason = False, ""
    if status == STATUS_BUDGET:
        exhausted = True
        w = (f"time budget {cfg.time_budget_s} s" if why == 0
             else f"{cfg.max_expanded_nodes} expansions")
        reason = f"search budget exhausted ({w}): best partial sequence"
    elif status == STATUS_EMPTY:
        reason = (f"no step sequence on the lattice reaches the goal within "
                  f"{cfg.search_margin_m} m of start and goal ({expanded} expansions)")
    return FootstepPlan(plan, bool(reached), int(expanded), float(value), exhausted, reason,
                        time.perf_counter() - s.t0)
