import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, box

from mplan.runtime import MotionCommand, Program, Reading, Simulator, World, execute
from mplan.runtime.istate import (
    CIRCUMSCRIBE,
    OrientationIState,
    PositionIState,
    safe_buffer,
    safe_disc,
)


@given(st.floats(0.01, 5.0), st.floats(0, 2 * math.pi))
def test_safe_disc_contains_the_true_disc(r, a):
    d = safe_disc((1.0, 2.0), r)
    assert d.covers(Point(1.0 + r * math.cos(a), 2.0 + r * math.sin(a)))
    # and is not much larger
    assert d.area <= math.pi * r * r * CIRCUMSCRIBE**2


def test_safe_buffer_of_a_square_contains_the_rounded_corners():
    b = safe_buffer(box(0, 0, 1, 1), 0.5)
    for k in range(91):  # the exact arc about the corner (1, 1)
        a = math.radians(k)
        assert b.covers(Point(1 + 0.5 * math.cos(a), 1 + 0.5 * math.sin(a)))
    # a plain shapely buffer inscribes the arc and misses points of it
    plain = box(0, 0, 1, 1).buffer(0.5, quad_segs=8)
    assert not all(plain.covers(Point(1 + 0.5 * math.cos(math.radians(k)), 1 + 0.5 * math.sin(math.radians(k))))
                   for k in range(91))


def world(eps=0.5, theta=0.1, mu=0.2):
    return World((0, 0, 10, 10), (("blk", ((4, 4), (6, 4), (6, 6), (4, 6))),),
                 friction_coefficient=mu, control_error=theta, sensing_error=eps)


def test_update_moving_is_buffer_cap_free_cap_disc():
    w = world()
    s = PositionIState.initial(w, box(1, 1, 2, 2))
    s2 = s.update(Reading((1.5, 1.0), True), 0.2, -math.pi / 2)
    assert s2.region.covers(box(1.1, 0.8, 1.9, 1.3).intersection(Point(1.5, 1.0).buffer(0.5)))
    assert s2.region.bounds[1] == pytest.approx(0.8 - 0.2 * (CIRCUMSCRIBE - 1), abs=1e-3)
    assert not s2.region.intersects(Point(1.5, 1.6))  # outside the sensing disc


def test_update_not_moving_keeps_only_sticking_points():
    w = world()
    s = PositionIState.initial(w, box(3, 0, 7, 1))
    s2 = s.update(Reading((5.0, 0.1), False), 0.1, -math.pi / 2)
    assert s2.region.length > 0 and s2.region.area < 1e-4
    x0, y0, x1, y1 = s2.region.bounds
    assert y1 < 1e-5 and x0 == pytest.approx(5 - math.sqrt(0.25 - 0.01), abs=0.02)
    assert s2.inside(LineString([(0, 0), (10, 0)]))
    assert not s2.inside(LineString([(5, 0), (10, 0)]))


def test_reachable_restricts_the_projection():
    w = world()
    s = PositionIState.initial(w, box(1, 1, 2, 2))
    s2 = s.project(0.5, -math.pi / 2, moving=True, reachable=box(1, 0, 2, 2))
    assert s2.region.bounds[0] >= 1 - 1e-4 and s2.region.bounds[2] <= 2 + 1e-4


def test_free_space_excludes_obstacles():
    w = world()
    s = PositionIState.initial(w, box(3.5, 3.5, 4.5, 4.5))
    assert not s.region.intersects(Point(4.2, 4.2))


@settings(max_examples=12, deadline=None)
@given(st.integers(0, 10_000), st.sampled_from(["random", "extremes", "adversarial"]))
def test_istate_always_contains_the_true_position(seed, nature):
    w = world(eps=0.4, theta=0.15, mu=0.3)
    goal = LineString([(0, 0), (10, 0)])
    prog = Program("p", "reach", (MotionCommand(-math.pi / 2 + 0.3, "stick", goal, None),), world=w,
                   start=box(1, 7, 9, 9), goal=goal)
    sim = Simulator(prog, nature=nature, seed=seed)
    trace = []
    checks = []

    def tracer(ev):
        trace.append(ev)
        if ev["event"] == "interval":
            x0, y0, x1, y1 = ev["istate_bounds"]
            x, y = sim.position
            assert x0 - 1e-6 <= x <= x1 + 1e-6 and y0 - 1e-6 <= y <= y1 + 1e-6
            checks.append(sim.position)

    try:
        execute(prog, sim, dt=0.1, max_time=40.0, trace=tracer)
    except Exception as exc:  # a timeout (stuck on the block) is fine here; soundness is not
        assert type(exc).__name__ == "StepTimeout"
    assert checks


def test_istate_soundness_step_by_step():
    w = world(eps=0.3, theta=0.2, mu=0.3)
    rng = np.random.default_rng(5)
    for seed in range(8):
        sim = Simulator(w, nature=["random", "extremes", "adversarial"][seed % 3], seed=seed,
                        start=(rng.uniform(1, 3), rng.uniform(7, 9)))
        s = PositionIState.initial(w, Point(sim.position).buffer(0.01))
        u = -math.pi / 2 + 0.4
        for _ in range(120):
            r = sim.move(u, 0.1)
            s = s.update(r, 0.1, u)
            assert not s.is_empty
            assert s.region.distance(Point(sim.position)) <= 1e-6


def test_orientation_istate_canonical_and_equality():
    o = OrientationIState(math.pi)
    assert not o.known and not o.equals([0.0])
    o2 = o.with_values([3 * math.pi / 4, -math.pi / 4, 7 * math.pi / 4 + 1e-9, 0.1])
    assert o2.values == pytest.approx((0.1, 3 * math.pi / 4))
    assert o2.equals([-math.pi / 4, 0.1 + math.pi])
    assert not o2.equals([0.1])
    assert o.with_values([math.pi - 1e-9]).values == (0.0,)


def test_orientation_after_uses_the_function_and_unknown_without_it():
    o = OrientationIState(math.pi / 2)

    def snap(part, orientations, angle):  # fake physics: rounds to a multiple of 90 deg from angle
        q = np.round((np.asarray(orientations) - angle) / (math.pi / 2)) * (math.pi / 2)
        return q + angle

    o1 = o.after(snap, ((0, 0), (1, 0), (1, 1), (0, 1)), 0.3)
    assert o1.values == pytest.approx((0.3,))
    assert o.after(None, (), 0.3).values is None
    o2 = o1.after(snap, (), 0.3 + math.pi / 2 * 0.4)
    assert o2.values == pytest.approx((0.3 + math.pi / 2 * 0.4,))
