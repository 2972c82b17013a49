"""Strong backprojections: closed-form cases and an independent brute-force search."""

import math

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st
from shapely import affinity
from shapely.geometry import LineString, MultiLineString, Point, Polygon, box

from mplan.compiler.solvers.backprojection import Backprojection, strong_backprojection
from mplan.compiler.solvers.forward import stick_set
from mplan.runtime.compliant import advance, can_stick_at, locate_contact, simulate
from mplan.runtime.world import World
from tests.helpers.block_scenes import CLUTTER, SQUARE, symmetric_region_case
from tests.helpers.chamfer_scene import DEG, chamfer

DOWN = -math.pi / 2

CHAMFER_GOAL = LineString([(44, 5), (56, 5)])


def hole(mu, theta, w=20.0, h=30.0):
    x0 = 50 - w / 2
    obstacles = (("L", ((0, 0), (x0, 0), (x0, h), (0, h))),
                 ("R", ((x0 + w, 0), (100, 0), (100, h), (x0 + w, h))))
    return World((0, 0, 100, 200), obstacles, mu, theta, 0.0), LineString([(x0, 0), (x0 + w, 0)])


@pytest.mark.parametrize("theta_deg", [3, 8, 15, 30])
@pytest.mark.parametrize("width", [10.0, 20.0])
def test_without_compliance_sb_is_the_triangle(theta_deg, width):
    th = theta_deg * DEG
    w = World((0, 0, 100, 400), (), 0.0, th, 0.0)
    x0 = 50 - width / 2
    sb = strong_backprojection(w, LineString([(x0, 0), (x0 + width, 0)]), DOWN)
    height = width / (2 * math.tan(th))
    assert isinstance(sb, Backprojection)
    assert sb.region.area == pytest.approx(width * height / 2, rel=1e-6)
    assert sb.region.equals_exact(sb.region, 0)  # valid polygon
    xs, ys = sb.region.exterior.xy
    assert max(ys) == pytest.approx(height, rel=1e-6)
    apex = [(x, y) for x, y in zip(xs, ys, strict=True) if abs(y - height) < 1e-4]
    assert apex and apex[0][0] == pytest.approx(50.0, abs=1e-5)
    # the goal edge is part of SB's lower-dimensional boundary
    assert sb.boundary.buffer(1e-6).covers(LineString([(x0, 0), (x0 + width, 0)]))


@pytest.mark.parametrize("theta_deg", [5, 10, 20])
@pytest.mark.parametrize("alpha_deg", [0, 10, 30])
def test_compliant_walls_guide_into_the_hole(theta_deg, alpha_deg):
    th, al = theta_deg * DEG, alpha_deg * DEG
    if th + al >= math.pi / 2:
        pytest.skip("walls stick")
    w, goal = hole(math.tan(al), th)
    sb = strong_backprojection(w, goal, DOWN)
    width, h = 20.0, 30.0
    expected = width * h + width * width / (4 * math.tan(th))
    assert sb.region.area == pytest.approx(expected, rel=1e-6)
    # the walls of the hole are in SB (the robot slides down them into the goal)
    for x in (40.0, 60.0):
        assert sb.boundary.buffer(1e-6).covers(LineString([(x, 0.5), (x, h - 0.5)]))
    top = max(sb.region.exterior.xy[1])
    assert top == pytest.approx(h + width / (2 * math.tan(th)), rel=1e-6)


@pytest.mark.parametrize("theta_deg", [5, 10, 20])
def test_sticky_walls_shrink_it_back_to_the_triangle(theta_deg):
    th = theta_deg * DEG
    al = math.pi / 2 - th + 2 * DEG  # theta + alpha > 90 deg: the vertical walls can stick
    w, goal = hole(math.tan(al), th)
    sb = strong_backprojection(w, goal, DOWN)
    height = 20.0 / (2 * math.tan(th))
    # points of the hole that can touch a wall are lost: only the goal's own triangle remains
    # (cut at the top of the hole if it is taller)
    tri = box(40, 0, 60, 200).intersection(
        LineString([(40, 0), (50, height), (60, 0)]).convex_hull)
    assert sb.region.symmetric_difference(tri).area == pytest.approx(0.0, abs=1e-4)
    assert not sb.boundary.buffer(1e-6).covers(LineString([(40, 1), (40, 2)]))


def test_wall_sliding_into_goal_is_in_the_boundary_part():
    w = chamfer()
    sb = strong_backprojection(w, CHAMFER_GOAL, 300 * DEG)
    # the right wall of the hole guides into the goal corner (56, 5)
    assert sb.boundary.buffer(1e-6).covers(LineString([(56, 6), (56, 19)]))
    assert sb.geometry.buffer(1e-6).covers(Point(56, 10))


def test_goal_region_and_mixed_goal():
    w = World((0, 0, 100, 100), (), 0.0, 10 * DEG, 0.0)
    goal = box(40, 20, 60, 30)
    sb = strong_backprojection(w, goal, DOWN)
    # the region goal plus the triangle above it
    height = 20 / (2 * math.tan(10 * DEG))
    assert sb.region.area == pytest.approx(200 + 20 * height / 2, rel=1e-6)
    sb2 = strong_backprojection(w, MultiLineString([[(40, 0), (60, 0)]]), DOWN)
    assert sb2.region.area == pytest.approx(20 * height / 2, rel=1e-6)


# --------------------------------------------------------------------------------------------
# Brute force: an independent search over nature's choices with the exact simulator steps


def brute_force_can_fail(world, goal, u, p, *, hold=2.5, max_states=60000):
    """True if some sequence of actual directions (the two cone extremes, switched every `hold`:
    their mixtures cover every direction of K) reaches a point where sticking is possible
    outside the goal."""
    th = world.control_error
    goal_buf = goal.buffer(1e-6)
    vs = (u - th, u + th)
    start = (float(p[0]), float(p[1]))
    stack = [(start, locate_contact(world, start))]
    seen = set()
    while stack:
        q, c = stack.pop()
        key = (round(q[0] * 20), round(q[1] * 20), c)
        if key in seen:
            continue
        seen.add(key)
        if len(seen) > max_states:
            raise RuntimeError("brute force exploded")
        if goal_buf.intersects(Point(q)):
            continue
        if can_stick_at(world, c, u):
            return True
        for v in vs:
            for d in (hold,):
                q2, moved, c2 = advance(world, q, c, v, d)
                if moved:
                    stack.append((q2, c2))
    return False


@pytest.mark.parametrize("theta_deg", [8, 0])
@pytest.mark.parametrize("direction_deg", [270, 285, 300, 315])
def test_brute_force_agrees_with_sb_membership(direction_deg, theta_deg):
    w = chamfer(theta=theta_deg * DEG)
    u = direction_deg * DEG
    sb = strong_backprojection(w, CHAMFER_GOAL, u)
    rng = np.random.default_rng(direction_deg)
    free = w.free_space
    edge = sb.geometry.boundary.union(free.boundary)
    # sample inside SB and outside it, away (> 1) from SB's and the obstacles' boundaries
    inside_pts = []
    minx, miny, maxx, maxy = sb.region.bounds
    for x, y in rng.uniform((minx, miny), (maxx, maxy), size=(400, 2)):
        pt = Point(x, y)
        if sb.region.contains(pt) and free.contains(pt) and edge.distance(pt) > 1.0:
            inside_pts.append((x, y))
    outside_pts = []
    for x, y in rng.uniform((0, 0), (100, 80), size=(400, 2)):
        pt = Point(x, y)
        if free.contains(pt) and not sb.geometry.covers(pt) and edge.distance(pt) > 1.0:
            outside_pts.append((x, y))
    inside_pts, outside_pts = inside_pts[:6], outside_pts[:20]
    assert len(inside_pts) >= 3 and len(outside_pts) >= 10
    for p in inside_pts:
        assert not brute_force_can_fail(w, CHAMFER_GOAL, u, p), (direction_deg, p, "in SB")
    for p in outside_pts:
        assert brute_force_can_fail(w, CHAMFER_GOAL, u, p), (direction_deg, p, "not in SB")


def test_empty_when_goal_unreachable():
    w = World((0, 0, 10, 10), (), 0.0, 5 * DEG, 0.0)
    sb = strong_backprojection(w, LineString([(0, 10), (10, 10)]), DOWN)  # the ceiling
    assert sb.region.is_empty




@pytest.mark.parametrize("theta_deg", [6, 0])
@pytest.mark.parametrize("direction_deg,mu", [(270, 0.0), (280, 0.1), (260, 0.3)])
def test_brute_force_in_a_cluttered_scene(direction_deg, mu, theta_deg):
    """Several obstacles: shadows, bending around vertices and wall reflections."""
    w = World((0, 0, 100, 100), CLUTTER, mu, theta_deg * DEG, 0.0)
    goal = LineString([(25, 0), (70, 0)])
    u = direction_deg * DEG
    sb = strong_backprojection(w, goal, u)
    rng = np.random.default_rng(direction_deg)
    free = w.free_space
    edge = sb.geometry.boundary.union(free.boundary)
    ins, outs = [], []
    for x, y in rng.uniform((0, 0), (100, 100), size=(600, 2)):
        pt = Point(x, y)
        if not free.contains(pt) or edge.distance(pt) < 1.0:
            continue
        (ins if sb.region.contains(pt) else outs).append((x, y))
    assert len(ins) >= 5 and len(outs) >= 5
    for p in ins[:6]:
        assert not brute_force_can_fail(w, goal, u, p), (p, "in SB")
    for p in outs[:15]:
        assert brute_force_can_fail(w, goal, u, p), (p, "not in SB")


# --------------------------------------------------------------------------------------------
# A degenerate cone: no control error, the two extreme rays coincide (and run along walls)

SQUARE_GOAL = LineString([(45, 10), (55, 10)])


def square_hole(theta=0.0, mu=0.1):
    return World((0, 0, 100, 80), SQUARE, mu, theta, 0.0)


@pytest.mark.parametrize("theta_deg", [0.0, 1e-6])
def test_straight_down_without_control_error_is_the_column_above_the_hole(theta_deg):
    sb = strong_backprojection(square_hole(theta_deg * DEG), SQUARE_GOAL, DOWN)
    # every point with 45 < x < 55 falls straight onto the floor of the hole, every other
    # point onto a block top (where it sticks: mu > 0)
    assert sb.region.symmetric_difference(box(45, 10, 55, 80)).area == pytest.approx(0, abs=1e-9)
    assert sb.contains(Point(50, 50))
    assert not sb.geometry.covers(Point(44.9, 50)) and not sb.geometry.covers(Point(55.1, 50))


@pytest.mark.parametrize("theta_deg", [0.0, 1e-6])
def test_chamfered_hole_without_control_error_closed_form(theta_deg):
    """x in (40, 60) falls into the hole (the chamfers are steeper than the friction cone,
    21.8 deg > 5.7 deg from the vertical, so the robot slides down them); elsewhere onto a
    block top."""
    sb = strong_backprojection(chamfer(theta=theta_deg * DEG), CHAMFER_GOAL, DOWN)
    expected = Polygon([(40, 80), (40, 30), (44, 20), (44, 5), (56, 5), (56, 20), (60, 30),
                        (60, 80)])
    assert sb.region.area == pytest.approx(20 * 50 + 12 * 15 + (12 + 20) / 2 * 10)
    assert sb.region.symmetric_difference(expected).area == pytest.approx(0, abs=1e-9)


def mirror(g, x=50.0):
    return affinity.scale(g, -1, 1, origin=(x, 0))


@pytest.mark.parametrize("theta_deg", [0, 1e-6, 1, 10])
@pytest.mark.parametrize("scene", ["square", "chamfer", "square region", "chamfer region",
                                   "floating region"])
def test_mirror_symmetric_scene_has_a_mirror_symmetric_sb(scene, theta_deg):
    """Edge goals, and goal regions in free space (tracks that end on the goal's boundary)."""
    th = theta_deg * DEG
    if scene.endswith(" region"):
        w, goal = symmetric_region_case(scene.split()[0], th)
    else:
        w, goal = (square_hole(th), SQUARE_GOAL) if scene == "square" else (chamfer(theta=th),
                                                                            CHAMFER_GOAL)
    sb = strong_backprojection(w, goal, DOWN)
    assert not sb.region.is_empty
    assert sb.region.symmetric_difference(mirror(sb.region)).area < 1e-9
    assert shapely.hausdorff_distance(sb.geometry, mirror(sb.geometry)) < 1e-6
    # mirrored commands give mirrored backprojections
    for deg in (280, 300):
        a = strong_backprojection(w, goal, deg * DEG)
        b = strong_backprojection(w, goal, (540 - deg) * DEG)
        assert a.region.symmetric_difference(mirror(b.region)).area < 1e-9


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(x=st.floats(1, 99), y=st.floats(31, 79), u_deg=st.floats(200, 340))
@example(x=67.0, y=31.0, u_deg=264.0)  # a slow slide, 6 deg from the normal, then the chamfer
@example(x=50.0, y=50.0, u_deg=270.0)
def test_without_control_error_sb_and_forward_projection_follow_the_one_trajectory(x, y, u_deg):
    """theta = 0: nature has no choice, so the simulator's single run decides SB membership,
    and the forward projection's stick set from a point is exactly where that run stops."""
    w = chamfer(theta=0.0)
    u = u_deg * DEG
    # slides barely outside the friction cone are slow: time enough to end (no switching
    # needed, nature has one choice)
    res = simulate(w, np.array([(x, y)]), u, nature="random", rng=0, stop=CHAMFER_GOAL,
                   max_time=1e9, switch_time=1e12)
    end = Point(res.final_positions[0])
    in_goal = bool(res.touched[0])
    assert in_goal or res.stuck[0]
    sb = strong_backprojection(w, CHAMFER_GOAL, u)
    p = Point(x, y)
    # points closer than this to SB's boundary (tracks) are decided by closure: skip them
    assume(sb.geometry.boundary.distance(p) > 1e-6 or sb.geometry.is_empty)
    assert sb.geometry.covers(p) == in_goal, (p, end)
    stuck = stick_set(w, p, u)
    if res.stuck[0]:
        assert stuck.hausdorff_distance(end) < 1e-6, (p, end, stuck)
