"""An independent optimal orienting search, shared by the squeeze and push tests.

A breadth-first search over the finite abstraction: a state is the set of possible
orientations (stable orientations modulo the period T, up to a common translation, which any
action angle can absorb); the actions are one angle per cell between critical angles (where
some orientation of the set meets a breakpoint of the step function). It uses only the exact
step function (`period`, `breakpoints`, `values`, `apply`), never the planner.
"""

from __future__ import annotations

from collections import deque

import numpy as np

CELL_TOL = 1e-8  # cells narrower than this are (numerically) no room for an action
ROUND = 1e-7  # orientations closer than this are one orientation


def canonical(points, t: float):
    """Translation-invariant key and representative (first point at 0) of a set on R/tZ."""
    p = np.sort(np.mod(np.asarray(points, dtype=float), t))
    keep = [p[0]]
    for x in p[1:]:
        if x - keep[-1] > ROUND:
            keep.append(x)
    if len(keep) > 1 and keep[0] + t - keep[-1] <= ROUND:
        keep.pop()
    p = np.array(keep)
    gaps = np.diff(np.append(p, p[0] + t))
    q = np.round(gaps / ROUND).astype(np.int64)
    best = min(range(len(q)), key=lambda i: tuple(np.roll(q, -i)))
    return tuple(np.roll(q, -best)), np.mod(p - p[best], t)


def brute_force_length(step_function, max_len: int = 20) -> int:
    """The fewest actions that leave one orientation from any start (after any first action,
    every stable orientation is possible)."""
    sf = step_function
    t = sf.period
    crit = np.unique(np.mod(sf.breakpoints, t))
    key, rep = canonical(np.mod(-sf.values, t), t)
    if len(key) == 1:
        return 1
    seen, frontier = {key}, deque([(rep, 1)])
    while frontier:
        pts, depth = frontier.popleft()
        if depth >= max_len:
            continue
        cu = np.sort(np.mod((pts[:, None] + crit[None, :]).ravel(), t))  # u - x at a breakpoint
        nxt = np.append(cu[1:], cu[0] + t)
        wide = nxt - cu > CELL_TOL
        for u in 0.5 * (cu[wide] + nxt[wide]):
            k2, r2 = canonical(u - sf.apply(u - pts), t)
            if len(k2) == 1:
                return depth + 1
            if k2 not in seen:
                seen.add(k2)
                frontier.append((r2, depth + 1))
    raise AssertionError("brute force found no plan")
