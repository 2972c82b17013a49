"""Push (single fence) planning: radius function, push function, plans, verification."""

import math

import numpy as np
import pytest

from mplan.compiler.solvers.orient_search import NoPlan
from mplan.compiler.solvers.part_model import DegeneratePart
from mplan.compiler.solvers.push import (
    plan_push,
    polygon_centroid,
    push_function,
    radius_function,
)
from mplan.compiler.verify.squeeze import verify_push_plan
from mplan.runtime.squeeze_physics import simulate_push_many
from tests.helpers.orient_brute import brute_force_length

RECT = [(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (0.0, 1.0)]
L_SHAPE = [(0, 0), (3, 0), (3, 1), (1, 1), (1, 2), (0, 2)]


def regular(n, r=1.0, rot=0.0, tx=0.0, ty=0.0):
    return [
        (tx + r * math.cos(rot + 2 * math.pi * i / n), ty + r * math.sin(rot + 2 * math.pi * i / n))
        for i in range(n)
    ]


def brute_radius(vertices, center, phi):
    v = np.asarray(vertices, dtype=float) - center
    return (np.cos(phi)[:, None] * v[None, :, 0] + np.sin(phi)[:, None] * v[None, :, 1]).max(axis=1)


def test_centroid_is_of_the_polygon_not_its_hull():
    assert np.allclose(polygon_centroid(L_SHAPE), [1.25, 0.75])
    assert np.allclose(polygon_centroid(L_SHAPE[::-1]), [1.25, 0.75])  # orientation-free


@pytest.mark.parametrize("part", [RECT, L_SHAPE, regular(5, 1, 0.2, 3, 1), [(0, 0), (4, 0), (1, 1)]])
def test_radius_function_matches_brute_force(part):
    rf = radius_function(part)
    c = polygon_centroid(part)
    phi = np.linspace(-7, 7, 4001)
    assert np.max(np.abs(rf.evaluate(phi) - brute_radius(part, c, phi))) < 1e-12
    for m in rf.minima:
        r = brute_radius(part, c, np.array([m - 1e-6, m, m + 1e-6]))
        assert r[0] > r[1] < r[2]
    for m in rf.maxima:
        r = brute_radius(part, c, np.array([m - 1e-6, m, m + 1e-6]))
        assert r[0] < r[1] > r[2]


@pytest.mark.parametrize(
    "part, period_deg",
    [(RECT, 180), (regular(4, 1, 0.3, 2, 2), 90), (regular(3), 120), (regular(6), 60), (L_SHAPE, 360)],
)
def test_push_function_period(part, period_deg):
    assert math.degrees(push_function(part).period) == pytest.approx(period_deg, abs=1e-9)


@pytest.mark.parametrize(
    "part",
    [RECT, L_SHAPE, [(0, 0), (4, 0), (1, 1)], regular(3), np.random.default_rng(1).normal(size=(12, 2))],
)
def test_push_plans_verified_and_optimal(part):
    plan = verify_push_plan(part, plan_push(part))
    assert plan.kind == "push" and plan.steps[0].angle_rad == 0.0
    assert all(0 <= s.angle_rad < 2 * math.pi for s in plan.steps)
    v = plan.verification
    assert v["simulation"]["passed"] == 10000 and v["perturbed_simulation"]["passed"] == 10000
    assert v["exact"]["passed"]
    assert len(plan.steps) == brute_force_length(push_function(part))
    assert len(plan.final_orientations_rad) == round(2 * math.pi / plan.period_rad)


def test_asymmetric_part_is_oriented_completely():
    plan = verify_push_plan(L_SHAPE, plan_push(L_SHAPE))
    assert plan.period_rad == pytest.approx(2 * math.pi)
    assert len(plan.final_orientations_rad) == 1
    x = np.random.default_rng(0).uniform(0, 2 * math.pi, 5000)
    for s in plan.steps:
        x = simulate_push_many(L_SHAPE, x, s.angle_rad)
    d = np.mod(x - plan.final_orientations_rad[0] + math.pi, 2 * math.pi) - math.pi
    assert np.max(np.abs(d)) < 1e-9


def test_explicit_center_changes_the_plan():
    c = (0.3, 0.3)
    plan = verify_push_plan(RECT, plan_push(RECT, center=c), center=c, samples=3000)
    assert plan.period_rad == pytest.approx(2 * math.pi)  # symmetry broken by the centre
    assert len(plan.final_orientations_rad) == 1
    with pytest.raises(DegeneratePart):
        plan_push(RECT, center=(5.0, 5.0))  # outside the part


def test_push_margin_request():
    plan = plan_push(RECT)
    assert plan.margin_rad > 0
    with pytest.raises(NoPlan, match="best margin found"):
        plan_push(RECT, gripper_error_rad=plan.margin_rad * 2)
    with pytest.raises(DegeneratePart):
        plan_push([(0, 0), (1, 1), (2, 2)])
