"""Squeeze plans against the independent simulation and a brute-force optimal search.

The brute force (tests/helpers/orient_brute.py) is a breadth-first search over the finite
abstraction of sets of stable orientations; it uses only the exact step function, not the
planner.
"""

import math

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from mplan.compiler.solvers.squeeze import DegeneratePart, plan_squeeze, squeeze_function
from mplan.compiler.verify.squeeze import verify_squeeze_plan
from tests.helpers import orient_brute


def brute_force_length(vertices, max_len=20):
    return orient_brute.brute_force_length(squeeze_function(vertices), max_len)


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
