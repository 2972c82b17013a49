"""Squeeze plans against the independent simulation and a brute-force optimal search.

The brute force is a breadth-first search over the finite abstraction: a state is
the set of possible orientations (stable orientations, modulo the period T and
up to a common translation, which any squeeze angle can absorb); the actions are
one squeeze angle per cell between critical angles (where some orientation of
the set meets a maximum of the squeeze function).  It uses only the exact step
function, not the planner.
"""

import math
from collections import deque

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from mplan.compiler.solvers.squeeze import DegeneratePart, plan_squeeze, squeeze_function
from mplan.compiler.verify.squeeze import verify_squeeze_plan

CELL_TOL = 1e-8  # cells narrower than this are (numerically) no room for a squeeze
ROUND = 1e-7


def _canonical(points, t):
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
    n = len(q)
    best = min(range(n), key=lambda i: tuple(np.roll(q, -i)))
    key = tuple(np.roll(q, -best))
    rep = np.mod(p - p[best], t)
    return key, rep


def brute_force_length(vertices, max_len=20):
    sf = squeeze_function(vertices)
    t = sf.period
    crit = np.unique(np.mod(sf.breakpoints, t))
    first = np.mod(-sf.values, t)  # after any first squeeze: every stable orientation
    key, rep = _canonical(first, t)
    if len(key) == 1:
        return 1
    seen = {key}
    frontier = deque([(rep, 1)])
    while frontier:
        pts, depth = frontier.popleft()
        if depth >= max_len:
            continue
        # critical squeeze angles: u - x at a maximum
        cu = np.sort(np.mod((pts[:, None] + crit[None, :]).ravel(), t))
        nxt = np.append(cu[1:], cu[0] + t)
        wide = nxt - cu > CELL_TOL
        for u in 0.5 * (cu[wide] + nxt[wide]):
            new = u - sf.apply(u - pts)
            k2, r2 = _canonical(new, t)
            if len(k2) == 1:
                return depth + 1
            if k2 not in seen:
                seen.add(k2)
                frontier.append((r2, depth + 1))
    raise AssertionError("brute force found no plan")


def near_regular(n, factor=1.03):
    pts = [(math.cos(2 * math.pi * i / n), math.sin(2 * math.pi * i / n)) for i in range(n)]
    pts[0] = (pts[0][0] * factor, pts[0][1] * factor)
    return pts


def test_near_regular_polygons_need_long_plans():
    lengths = {}
    for n in range(3, 11):
        part = near_regular(n)
        plan = verify_squeeze_plan(part, plan_squeeze(part), samples=10000)
        lengths[n] = len(plan.steps)
        assert lengths[n] == brute_force_length(part), n
    # odd n: one stable orientation per edge mod pi; even n: parallel edges pair up
    assert [lengths[n] for n in (3, 5, 7, 9)] == [3, 5, 7, 9]
    assert [lengths[n] for n in (4, 6, 8, 10)] == [2, 3, 4, 5]


@st.composite
def convex_polygons(draw):
    n = draw(st.integers(3, 20))
    angles = draw(st.lists(st.floats(0, 2 * math.pi, allow_nan=False), min_size=n, max_size=n))
    radii = draw(st.lists(st.floats(0.2, 1.0), min_size=n, max_size=n))
    sx = draw(st.floats(0.3, 3.0))
    pts = [(sx * r * math.cos(a), r * math.sin(a)) for a, r in zip(angles, radii, strict=True)]
    return pts


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(convex_polygons())
def test_random_convex_polygons_plans_are_verified_and_optimal(part):
    try:
        plan = plan_squeeze(part)
    except DegeneratePart:
        assume(False)
    arr = np.array(plan.hull)
    area = 0.5 * abs(np.sum(arr[:, 0] * np.roll(arr[:, 1], -1) - np.roll(arr[:, 0], -1) * arr[:, 1]))
    assume(area > 1e-3)
    plan = verify_squeeze_plan(part, plan, samples=400, seed=1)
    assert plan.verification["simulation"]["passed"] == 400
    assert plan.verification["exact"]["passed"]
    assert plan.margin_rad > 0
    assert len(plan.steps) == brute_force_length(part)


def test_fixed_random_polygons_full_samples():
    rng = np.random.default_rng(2024)
    for n in (3, 4, 6, 9, 13, 20):
        ang = np.sort(rng.uniform(0, 2 * math.pi, n))
        part = np.c_[np.cos(ang), 0.6 * np.sin(ang)]
        plan = verify_squeeze_plan(part, plan_squeeze(part), samples=10000, seed=n)
        assert plan.verification["simulation"]["passed"] == 10000
        assert plan.verification["perturbed_simulation"]["passed"] == 10000
        assert len(plan.steps) == brute_force_length(part)
