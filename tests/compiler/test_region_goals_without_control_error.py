"""Goal regions in free space and start regions with no control error (a degenerate cone: one
trajectory per point). Tracks end on a goal region's boundary or vertex, not only on walls.
Checked against closed forms, the simulator's single trajectory, mirror symmetry, and compiled
plans."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from shapely import affinity
from shapely.geometry import LineString, Point, Polygon, box

from mplan.compiler.cli import main
from mplan.compiler.solvers.backprojection import strong_backprojection
from mplan.compiler.solvers.forward import forward_projection
from mplan.compiler.solvers.preimage import _where
from mplan.runtime.compliant import simulate
from mplan.runtime.world import World
from tests.helpers.block_scenes import CLUTTER, symmetric_region_case
from tests.helpers.chamfer_scene import DEG

DOWN = -math.pi / 2
BLOCK = (("block", ((40, 40), (60, 40), (60, 60), (40, 60))),)
TRIANGLE = Polygon([(10, 10), (30, 10), (20, 30)])
DIAMOND = Polygon([(20, 10), (30, 20), (20, 30), (10, 20)])


def scene(obstacles=(), mu=0.2, theta=0.0):
    return World((0, 0, 100, 100), obstacles, mu, theta, 0.5)


def same_region(a, b):
    return a.symmetric_difference(b).area < 1e-9


def one_trajectory(world, points, u, stop=None):
    """The simulator's single run from each point (theta = 0: nature has no choice; slow
    slides get time enough to end)."""
    return simulate(world, np.array(points, dtype=float).reshape(-1, 2), u, nature="random",
                    rng=0, stop=stop, max_time=1e9, switch_time=1e12, record_paths=True)


# --------------------------------------------------------------------------------------------
# Strong backprojections: closed forms


@pytest.mark.parametrize("goal,u_deg,expected", [
    (box(10, 10, 30, 30), 270, box(10, 10, 30, 100)),
    (TRIANGLE, 270, box(10, 10, 30, 100)),
    (DIAMOND, 270, Polygon([(20, 10), (30, 20), (30, 100), (10, 100), (10, 20)])),
    (box(10, 10, 30, 30), 0, box(0, 10, 30, 30)),
    (box(10, 10, 30, 30), 225, Polygon([(10, 10), (30, 10), (100, 80), (100, 100), (80, 100),
                                        (10, 30)])),
])
def test_the_sb_of_a_goal_region_in_an_open_box_is_its_backward_sweep(goal, u_deg, expected):
    """Nothing above the goal: every point whose line along u meets the goal falls onto it;
    the others reach a wall, which the goal does not touch."""
    sb = strong_backprojection(scene(), goal, u_deg * DEG)
    assert same_region(sb.region, expected)
    assert sb.geometry.buffer(1e-9).covers(goal)
    past = affinity.translate(goal.centroid, 15 * math.cos(u_deg * DEG),
                              15 * math.sin(u_deg * DEG))
    assert not goal.covers(past) and not sb.geometry.covers(past)  # past the goal along u


@pytest.mark.parametrize("goal,expected", [
    (box(45, 10, 55, 30), box(45, 10, 55, 40)),
    (box(30, 10, 50, 30), shapely.union_all([box(30, 10, 50, 30), box(30, 30, 40, 100),
                                             box(40, 30, 50, 40)])),
])
def test_an_obstacle_above_the_goal_cuts_the_column_by_its_shadow(goal, expected):
    sb = strong_backprojection(scene(BLOCK), goal, DOWN)
    assert same_region(sb.region, expected)
    assert not sb.geometry.covers(Point(50, 60.0))  # on top of the block: sticks there
    assert not sb.geometry.covers(Point(50, 70))


@pytest.mark.parametrize("flip", [False, True])
def test_a_wall_and_corner_above_a_goal_corner_lead_into_it_along_the_track(flip):
    """The block's left wall x = 50 lies straight above the goal's corner (50, 30): the robot
    slides down the wall, leaves the block's corner (50, 40) along x = 50 and touches the goal
    at its corner. Only the track links them: the faces left of x = 50 fall to the floor."""
    def m(g):
        return affinity.scale(g, -1, 1, origin=(50, 0)) if flip else g

    world = scene(tuple((n, tuple(m(Polygon(c)).exterior.coords)[:-1])
                        for n, c in (("block", ((50, 40), (70, 40), (70, 60), (50, 60))),)))
    goal = m(box(50, 10, 60, 30))
    sb = strong_backprojection(world, goal, DOWN)
    assert same_region(sb.region, m(box(50, 10, 60, 40)))
    on_track = [m(Point(50, 50)), m(Point(50, 40)), m(Point(50, 35))]
    assert all(sb.geometry.covers(p) for p in on_track)
    assert sb.points.distance(m(Point(50, 40))) < 1e-9  # the corner, a vertex cell
    assert not sb.geometry.covers(m(Point(49.9, 50)))
    # the simulator agrees: from the wall and the corner the robot touches the goal
    assert one_trajectory(world, [(p.x, p.y) for p in on_track], DOWN, stop=goal).touched.all()
    assert not one_trajectory(world, [m(Point(49.9, 50)).coords[0]], DOWN, stop=goal).touched[0]


def test_a_goal_point_in_free_space_is_reached_along_its_track_only():
    """A lower-dimensional goal: the points whose trajectory passes through it are the track
    from it up to the block's bottom."""
    sb = strong_backprojection(scene(BLOCK), Point(50, 20), DOWN)
    assert sb.region.is_empty
    assert shapely.hausdorff_distance(sb.boundary, LineString([(50, 40), (50, 20)])) < 1e-9


@pytest.mark.parametrize("u,corner", [(2e-9, (0, 0)), (1e-8, (0, 0)), (5e-8, (0, 0)),
                                      (-1e-8, (0, 100)), (math.pi + 1e-8, (100, 100))])
def test_a_corner_whose_wall_u_grazes_still_moves(u, corner):
    """u a hair (more than the mechanics' 1e-9 rad, less than the sector tests' 1e-7) off a
    wall's direction, leaving it: from the corner the robot crosses to the far wall and sticks
    there. The corner is not in SB (it once had no motion at all, which counted as never
    failing)."""
    world = scene(mu=0.1)
    goal = box(40, 40, 60, 60)
    sb = strong_backprojection(world, goal, u)
    assert sb.points.is_empty or sb.points.distance(Point(corner)) > 1e-9
    res = one_trajectory(world, [corner], u, stop=goal)
    assert res.stuck[0] and not res.touched[0]


def test_a_vertex_below_a_snapped_ray_still_moves():
    """u = 270 deg - 1e-8 rad: the ray cast up from b's corner (70, 28) passes 3e-7 right of
    d's corner (70, 62) and is snapped onto it, so it runs exactly vertical, 1e-8 rad off u.
    From (70, 62) the robot falls to the floor and sticks: the corner is not in SB (it once had
    no motion at all)."""
    world = scene(CLUTTER, 0.1)
    goal = Polygon([(29.5, 29.2), (20.2, 23.0), (12.1, 34.1)])
    u = 1.5 * math.pi - 1e-8
    sb = strong_backprojection(world, goal, u)
    assert sb.points.is_empty or sb.points.distance(Point(70, 62)) > 1e-9
    res = one_trajectory(world, [(70, 62)], u, stop=goal)
    assert res.stuck[0] and not res.touched[0]


@pytest.mark.parametrize("start,u", [
    (box(53.4669653, 30.0058764, 72.9943239, 39.7695557), math.pi / 2 - 1e-8),
    (box(53.1863795, 50.1789181, 81.3413623, 64.2564095), 1.5 * math.pi - 1e-8),
])
def test_start_sides_nearly_along_u_are_followed(start, u):
    """The start box's sides are 1e-8 rad off u: snap rounding kinks the rays from its corners
    onto them, and the tracks end in free space (this once raised "a track of the arrangement
    ends off the free-space boundary"). Every simulated run stays in the forward projection."""
    world = scene(CLUTTER, 0.1)
    fp = forward_projection(world, start, u)
    rng = np.random.default_rng(1)
    free_start = start.intersection(world.free_space)
    x0, y0, x1, y1 = start.bounds
    pts = [p for p in rng.uniform((x0, y0), (x1, y1), (60, 2)) if free_start.contains(Point(p))]
    res = one_trajectory(world, pts, u)
    reach = fp.reachable.buffer(1e-6)
    for i, p in enumerate(pts):
        assert reach.covers(LineString(res.paths[i])), p
        if res.stuck[i]:
            assert fp.sticking.distance(Point(res.final_positions[i])) < 1e-6, p


# --------------------------------------------------------------------------------------------
# Strong backprojections: the single simulated trajectory decides membership


def random_cases(test):
    """A random region (from `seed`), friction and command, some commands along the walls."""
    return settings(max_examples=40, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])(given(
        seed=st.integers(0, 2**31 - 1), mu=st.sampled_from([0.0, 0.1, 0.3, 1.0]),
        u_deg=st.one_of(st.floats(0, 360), st.sampled_from([0.0, 90.0, 180.0, 270.0, 225.0])),
    )(test))


def random_case(seed, mu, u_deg):
    """The cluttered scene with friction mu, a random region in it, the command in radians."""
    rng = np.random.default_rng(seed)
    world = scene(CLUTTER, mu)
    return rng, world, random_region(rng, world), u_deg * DEG


def random_region(rng, world):
    c = rng.uniform(5, 95, 2)
    r = rng.uniform(2, 15)
    if rng.random() < 0.5:
        g = box(c[0] - r, c[1] - r / 2, c[0] + r, c[1] + r / 2)
    else:
        ang = np.sort(rng.uniform(0, 2 * math.pi, 3))
        g = Polygon([(c[0] + r * math.cos(a), c[1] + r * math.sin(a)) for a in ang])
    return g.intersection(world.free_space)  # a goal or start region in free space


@random_cases
@example(seed=10779, mu=0.0, u_deg=1.192092896e-07)  # slides up the right wall at 2e-9
def test_sb_membership_of_random_goal_regions_follows_the_one_trajectory(seed, mu, u_deg):
    rng, world, goal, u = random_case(seed, mu, u_deg)
    if goal.area < 1.0:
        return
    sb = strong_backprojection(world, goal, u)
    free = world.free_space
    # points on SB's boundary (tracks) are decided by closure: keep away from it
    edge = shapely.union_all([sb.region.boundary, sb.boundary, sb.points, free.boundary])
    pts = [p for p in rng.uniform(0, 100, (120, 2))
           if free.contains(Point(p)) and edge.distance(Point(p)) > 1e-6]
    res = one_trajectory(world, pts, u, stop=goal)
    # a run that neither sticks nor touches the goal in its time is sliding slower than about
    # 1e-8 (u within that of a wall's direction): undecided, not compared
    for p, touched, stuck in zip(pts, res.touched, res.stuck, strict=True):
        if touched or stuck:
            assert sb.geometry.covers(Point(p)) == bool(touched), (p, u_deg, mu, goal.wkt)
    # a vertex in SB (every way on from it touches the goal): the one run does not stick
    good = [v.point for v in world.vertices
            if not sb.points.is_empty and sb.points.distance(Point(v.point)) < 1e-9]
    if good:
        assert not one_trajectory(world, good, u, stop=goal).stuck.any(), (good, u_deg)


# --------------------------------------------------------------------------------------------
# Forward projections from start regions


@pytest.mark.parametrize("start,u_deg,sticking,region", [
    (box(30, 70, 70, 80), 270,
     [LineString([(30, 0), (40, 0)]), LineString([(40, 60), (60, 60)]),
      LineString([(60, 0), (70, 0)])],
     box(30, 0, 70, 80).difference(box(40, 0, 60, 60))),
    (Polygon([(20, 70), (45, 70), (30, 90)]), 270,
     [LineString([(20, 0), (40, 0)]), LineString([(40, 60), (45, 60)])],
     shapely.union_all([Polygon([(20, 70), (45, 70), (30, 90)]), box(20, 0, 40, 70),
                        box(40, 60, 45, 70)])),
    (box(10, 45, 20, 55), 0, [LineString([(40, 45), (40, 55)])], box(10, 45, 40, 55)),
])
def test_forward_projection_of_a_start_region_closed_form(start, u_deg, sticking, region):
    fp = forward_projection(scene(BLOCK), start, u_deg * DEG)
    assert shapely.hausdorff_distance(fp.sticking, shapely.union_all(sticking)) < 1e-9
    assert fp.sticking.length == pytest.approx(sum(s.length for s in sticking))
    assert same_region(fp.region, region)


@random_cases
def test_forward_projection_of_random_start_regions_holds_every_trajectory(seed, mu, u_deg):
    """Every simulated run from the start region stays in the reachable set and, if it
    sticks, stops in the stick set."""
    rng, world, start, u = random_case(seed, mu, u_deg)
    if start.area < 1.0:
        return
    fp = forward_projection(world, start, u)
    pts = []
    x0, y0, x1, y1 = start.bounds
    while len(pts) < 40:
        p = rng.uniform((x0, y0), (x1, y1))
        if start.contains(Point(p)):
            pts.append(p)
    res = one_trajectory(world, pts, u)
    reach = fp.reachable.buffer(1e-6)
    for i in range(len(pts)):
        path = res.paths[i]
        assert reach.covers(LineString(path) if len(path) > 1 else Point(path[0])), (pts[i],)
        if res.stuck[i]:
            assert fp.sticking.distance(Point(res.final_positions[i])) < 1e-6, (pts[i], u_deg)


# --------------------------------------------------------------------------------------------
# The mirror-symmetric scenes


@pytest.mark.parametrize("theta_deg", [0, 1e-6])
@pytest.mark.parametrize("case", ["square", "chamfer", "floating"])
def test_goal_regions_of_the_symmetric_scenes_closed_form(case, theta_deg):
    """Straight down onto goal regions in free space (test_backprojection checks their mirror
    symmetry for theta in 0, 1e-6, 1, 10 deg): above the square hole's floor, a column up to
    the top; a triangle in the chamfered hole, which the walls guide into, the hole plus the
    column x in (40, 60); a triangle floating above the hole, the column above its base."""
    world, goal = symmetric_region_case(case, theta_deg * DEG)
    expected = {"square": box(46, 12, 54, 80),
                "chamfer": Polygon([(40, 80), (40, 30), (44, 20), (44, 5), (56, 5), (56, 20),
                                    (60, 30), (60, 80)]),
                "floating": box(40, 50, 60, 80)}[case]
    assert same_region(strong_backprojection(world, goal, DOWN).region, expected)


# --------------------------------------------------------------------------------------------
# Compiling: examples/funnel.plan's scene without its control error line


FUNNEL = """units mm
scene funnel {{
    bounds (0, 0) (100, 100)
    obstacle left  polygon (0, 0) (45, 0) (45, 10) (0, 60)
    obstacle right polygon (55, 0) (100, 0) (100, 60) (55, 10)
    friction angle 10 deg
    sensing error 0.5
}}
task enter_throat {{
    scene funnel
    start disc (50, 80) 8
    goal region {goal}
    directions {directions}
    max steps 2
    terminate {termination}
}}
"""
FUNNEL_WORLD = World((0, 0, 100, 100), (("left", ((0, 0), (45, 0), (45, 10), (0, 60))),
                                        ("right", ((55, 0), (100, 0), (100, 60), (55, 10)))),
                     math.tan(10 * DEG), 0.0, 0.5)


def _compile_json(tmp_path, capsys, **fields):
    src = tmp_path / "funnel.plan"
    src.write_text(FUNNEL.format(**fields))
    out = tmp_path / "plan.json"
    code = main(["compile", str(src), "--emit", "json", "-o", str(out)])
    return code, (json.loads(out.read_text()) if code == 0 else None), capsys.readouterr()


@pytest.mark.parametrize("termination,goal,directions", [
    ("sense", "box (46, 1) (54, 9)", "8"),
    ("sense", "disc (50, 5) 4", "8"),
    ("stick", "polygon (45, 0) (55, 0) (50, 9)", "270 deg"),
])
def test_a_goal_region_task_without_control_error_plans_and_verifies(tmp_path, capsys,
                                                                     termination, goal,
                                                                     directions):
    code, doc, cap = _compile_json(tmp_path, capsys, goal=goal, directions=directions,
                                   termination=termination)
    assert code == 0, cap.err
    (task,) = doc["tasks"]
    assert task["steps"][-1]["termination"]["type"] == termination
    v = task["verification"]
    assert v["exact"]["passed"] == v["exact"]["checks"] > 0
    assert v["simulation"]["successes"] == v["simulation"]["runs"] > 0
    assert v["execution"]["successes"] == v["execution"]["runs"] > 0


def test_a_goal_region_off_the_walls_cannot_be_stuck_in_and_the_reason_is_true(tmp_path,
                                                                              capsys):
    """box (46, 1) (54, 9) touches no wall, so no stick plan exists; every place the message
    says the robot sticks outside the goal is where some simulated run from the start disc
    stops under some candidate direction."""
    code, _, cap = _compile_json(tmp_path, capsys, goal="box (46, 1) (54, 9)", directions="8",
                                 termination="stick")
    assert code == 1 and "[E700]" in cap.err and "internal error" not in cap.err
    assert not (tmp_path / "plan.json").exists()
    places = re.search(r"can stick outside the goal: on (.*?); no sequence", cap.err)
    named = re.findall(r"(?:^|, )(the .+?) \(\d+ direction\(s\)\)", places.group(1))
    assert named
    rng = np.random.default_rng(0)
    pts = [(50 + 8 * r * math.cos(a), 80 + 8 * r * math.sin(a))
           for r, a in zip(np.sqrt(rng.uniform(0, 1, 200)), rng.uniform(0, 2 * math.pi, 200),
                           strict=True)]
    stops = set()
    for k in range(8):
        res = one_trajectory(FUNNEL_WORLD, pts, 2 * math.pi * k / 8)
        for end, stuck in zip(res.final_positions, res.stuck, strict=True):
            if stuck:
                stops.update(_where(FUNNEL_WORLD, Point(end)))
    assert set(named) <= stops, (named, stops)
