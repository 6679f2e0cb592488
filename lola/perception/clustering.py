"""Clustering (paper 4.2): the cloud without the ground split into objects.

The points are put into a voxel grid of edge ``voxel_m``; occupied voxels that touch (the
26 neighbours of a voxel) belong to one cluster (connected components, union-find in a
numba kernel over the sorted voxel keys). Clusters with fewer than ``min_points`` points
are dropped (sensor noise, stray returns).
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: Voxel coordinates are offset by this and packed 21 bits each into one int64.
_OFFSET = 1 << 20
_BITS = 21


@njit(cache=True, nogil=True)
def _find(parent, i):
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@njit(cache=True, nogil=True)
def _components(keys_sorted, cells):
    """Component label (0..k-1) of each unique voxel: ``keys_sorted`` (m,) packed keys,
    ``cells`` (m, 3) their integer coordinates (offset)."""
    m = keys_sorted.shape[0]
    parent = np.arange(m)
    for i in range(m):
        x, y, z = cells[i, 0], cells[i, 1], cells[i, 2]
        for dx in range(-1, 2):
            for dy in range(-1, 2):
                for dz in range(-1, 2):
                    # each neighbour pair once: only the "larger" half of the 26
                    if dx * 9 + dy * 3 + dz <= 0:
                        continue
                    key = ((x + dx) << (2 * _BITS)) | ((y + dy) << _BITS) | (z + dz)
                    j = np.searchsorted(keys_sorted, key)
                    if j < m and keys_sorted[j] == key:
                        ri, rj = _find(parent, i), _find(parent, j)
                        if ri != rj:
                            parent[max(ri, rj)] = min(ri, rj)
    labels = np.empty(m, dtype=np.int64)
    index = -np.ones(m, dtype=np.int64)
    k = 0
    for i in range(m):
        r = _find(parent, i)
        if index[r] < 0:
            index[r] = k
            k += 1
        labels[i] = index[r]
    return labels


def cluster_points(points_W: np.ndarray, voxel_m: float = 0.03, min_points: int = 10
                   ) -> list[np.ndarray]:
    """Index arrays into ``points_W`` (n, 3), one per cluster, largest first (see the
    module docstring). ValueError for a bad voxel size or points beyond the grid (about
    31 km at 3 cm)."""
    if not voxel_m > 0.0:
        raise ValueError(f"voxel_m must be > 0, got {voxel_m!r}")
    p = np.asarray(points_W, dtype=float).reshape(-1, 3)
    if len(p) == 0:
        return []
    cells = np.floor(p / voxel_m).astype(np.int64) + _OFFSET
    if cells.min() < 0 or cells.max() >= (1 << _BITS):
        raise ValueError("points beyond the voxel grid's extent")
    keys = (cells[:, 0] << (2 * _BITS)) | (cells[:, 1] << _BITS) | cells[:, 2]
    unique, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    labels = _components(unique, cells[first])[inverse.reshape(-1)]
    counts = np.bincount(labels)
    order = np.argsort(-counts, kind="stable")
    return [np.flatnonzero(labels == k) for k in order if counts[k] >= min_points]
