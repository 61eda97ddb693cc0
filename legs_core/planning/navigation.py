"""Shortest motion-primitive paths over packed poses, for the reactive planners."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def first_moves(next_pose, start):  # type: ignore[no-untyped-def]
    """Breadth-first search from `start`: per pose its distance in primitives (-1 if unreachable)
    and the first primitive of one shortest path to it (-1 for the start itself)."""
    n = next_pose.shape[0]
    dist = np.full(n, -1, dtype=np.int64)
    first = np.full(n, -1, dtype=np.int64)
    queue = np.empty(n, dtype=np.int64)
    dist[start] = 0
    queue[0] = start
    head, tail = 0, 1
    while head < tail:
        pose = queue[head]
        head += 1
        for a in range(next_pose.shape[1]):
            nxt = next_pose[pose, a]
            if dist[nxt] < 0:
                dist[nxt] = dist[pose] + 1
                first[nxt] = a if pose == start else first[pose]
                queue[tail] = nxt
                tail += 1
    return dist, first


def viewing_poses(
    fan_start: np.ndarray, fan_cells: np.ndarray, fan_p: np.ndarray, min_p: np.ndarray
) -> list[np.ndarray]:
    """For every cell c, the packed poses that see it with P_v >= min_p[c]."""
    poses = np.repeat(np.arange(fan_start.size - 1), np.diff(fan_start))
    order = np.argsort(fan_cells, kind="stable")
    bounds = np.searchsorted(fan_cells[order], np.arange(min_p.size + 1))
    out = []
    for c in range(min_p.size):
        entries = order[bounds[c] : bounds[c + 1]]
        out.append(poses[entries[fan_p[entries] >= min_p[c]]])
    return out
