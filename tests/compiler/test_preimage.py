"""The preimage planner: the chamfered hole, region goals with sensing, failure reasons."""

import math

import pytest
from shapely.geometry import LineString, Point, box

from mplan.compiler.solvers.backprojection import strong_backprojection
from mplan.compiler.solvers.forward import stick_set
from mplan.compiler.solvers.preimage import MoveStep, NoPlan, ReachPlan, plan_reach
from mplan.runtime.world import World
from tests.helpers.chamfer_scene import DEG, DIRS, GOAL, START, chamfer
from tests.helpers.square_hole import square_hole_plan


def test_one_step_fails_for_the_wide_start_box():
    w = chamfer()
    with pytest.raises(NoPlan) as exc:
        plan_reach(w, START, GOAL, directions_rad=DIRS, max_steps=1)
    assert "stick" in str(exc.value)
    # straight down: the block tops hold the robot
    T = stick_set(w, START, 270 * DEG)
    assert not T.difference(GOAL.buffer(1e-6)).is_empty
    assert not strong_backprojection(w, GOAL, 270 * DEG).contains(START)


def test_two_step_plan_for_the_chamfered_hole():
    w = chamfer()
    plan = plan_reach(w, START, GOAL, directions_rad=DIRS, max_steps=3)
    assert isinstance(plan, ReachPlan) and len(plan.steps) == 2
    first, last = plan.steps
    assert all(isinstance(s, MoveStep) for s in plan.steps)
    assert first.termination == last.termination == "stick"
    # first at a slant into a side wall, so the robot slides up it into a top corner of the
    # bounds (straight into the wall it could slide to and fro for ever), then a slant down
    # into the hole
    off_normal = math.acos(abs(math.cos(first.direction_rad)))  # angle to the wall's normal
    assert theta_plus_alpha(w) < off_normal < math.pi / 2 - w.control_error
    corners = [(round(p.x, 9), round(p.y, 9)) for p in getattr(first.terminal_set, "geoms",
                                                                 [first.terminal_set])]
    assert len(corners) == 1 and corners[0] in ((0.0, 80.0), (100.0, 80.0))
    assert 0 < abs(math.cos(last.direction_rad)) < 0.9 and math.sin(last.direction_rad) < 0
    assert first.terminal_set.equals(last.start_set)
    assert GOAL.buffer(1e-6).covers(last.terminal_set)
    assert first.preimage.buffer(1e-6).covers(first.start_set)
    assert last.preimage.buffer(1e-6).covers(last.start_set)
    assert last.subgoal.equals(GOAL)
    assert first.reachable.buffer(1e-6).covers(START)


def theta_plus_alpha(w):
    return w.control_error + w.friction_angle


def test_straight_into_a_wall_may_never_stop():
    """Under u = 180 deg the robot can stick on the wall x = 0 (theta > alpha), but nature can
    also slide it up or down there for ever: a stick command might never end. The planner
    must not use it, and the reason says so; the simulator's extremes nature shows it."""
    import numpy as np

    from mplan.runtime.compliant import simulate

    w = chamfer()
    wall = LineString([(0, 30), (0, 80)])
    with pytest.raises(NoPlan) as exc:  # every point where it can stick is in the goal wall ...
        plan_reach(w, START, wall, directions_rad=[math.pi], max_steps=1)
    assert "to and fro" in str(exc.value)  # ... but it may never stop there
    # at a slant it slides up the wall into the corner (0, 80), where it must stop
    plan = plan_reach(w, START, wall, directions_rad=[165 * DEG], max_steps=1)
    assert plan.steps[0].terminal_set.distance(Point(0, 80)) < 1e-9
    with pytest.raises(NoPlan):
        plan_reach(w, START, GOAL, directions_rad=[math.pi, 300 * DEG], max_steps=3)
    res = simulate(w, np.array([[50.0, 45.0]] * 20), math.pi, nature="extremes",
                   rng=np.random.default_rng(1), max_time=2000.0)
    on_wall = np.abs(res.final_positions[:, 0]) < 1e-6
    assert on_wall.all() and not res.stuck.any()


def test_the_hand_plan_left_then_300_reaches_the_goal():
    """The issue's hand plan is right about where the robot can stick; it is only the
    termination of its first step that nature can defeat (see the test above)."""
    w = chamfer()
    T = stick_set(w, START, math.pi)
    assert LineString([(0, 30), (0, 80)]).buffer(1e-6).covers(T)
    T2 = stick_set(w, T, 300 * DEG)
    assert GOAL.buffer(1e-6).covers(T2)
    assert strong_backprojection(w, GOAL, 300 * DEG).contains(T)


def test_high_friction_slanted_slide_sticks():
    w = chamfer(mu=0.5)
    # 300 deg is 30 deg off the block top's normal: inside theta + alpha = 34.6 deg, it sticks
    assert not GOAL.buffer(1e-6).covers(stick_set(w, LineString([(0, 30), (0, 80)]), 300 * DEG))
    try:
        plan = plan_reach(w, START, GOAL, directions_rad=DIRS, max_steps=3)
    except NoPlan as e:
        assert "stick" in str(e)
        return
    last = plan.steps[-1]
    # a direction at least 34.6 deg away from straight down, i.e. shallower than 300 / 240
    assert abs(math.cos(last.direction_rad)) > math.sin(34.6 * DEG)
    assert GOAL.buffer(1e-6).covers(last.terminal_set)


def test_region_goal_with_sense_termination():
    w = World((0, 0, 100, 100), (), 0.3, 5 * DEG, 0.5)
    goal = box(30, 20, 70, 40)
    plan = plan_reach(w, box(45, 70, 55, 80), goal, directions_rad=DIRS, max_steps=2)
    assert len(plan.steps) == 1
    step = plan.steps[0]
    assert step.termination == "sense"
    assert step.direction_rad % (2 * math.pi) == pytest.approx(270 * DEG)
    assert goal.buffer(1e-6).covers(step.terminal_set)
    trig = goal.buffer(-2 * w.sensing_error)
    assert strong_backprojection(w, trig, step.direction_rad).contains(step.start_set)


def test_region_goal_smaller_than_two_epsilon_gives_the_epsilon_reason():
    w = World((0, 0, 100, 100), (), 0.3, 5 * DEG, 0.5)
    goal = box(49.6, 40, 50.4, 40.8)  # 0.8 wide < 2 eps = 1.0
    with pytest.raises(NoPlan) as exc:
        plan_reach(w, box(49, 70, 51, 72), goal, directions_rad=DIRS, max_steps=2,
                   termination="sense")
    assert "epsilon" in str(exc.value)
    with pytest.raises(NoPlan) as exc:
        plan_reach(w, box(49, 70, 51, 72), goal, directions_rad=DIRS, max_steps=2)
    assert "epsilon" in str(exc.value)


def test_everything_sticks_gives_a_reason_not_a_traceback():
    w = chamfer(mu=2.0, theta=60 * DEG)
    with pytest.raises(NoPlan) as exc:
        plan_reach(w, START, GOAL, directions_rad=DIRS, max_steps=2)
    msg = str(exc.value)
    assert "stick" in msg and "obstacle" in msg or "bounds" in msg


def test_message_names_the_block_top():
    # only straight down is a candidate: the wide box sticks on the blocks' tops
    w = chamfer()
    with pytest.raises(NoPlan) as exc:
        plan_reach(w, START, GOAL, directions_rad=[270 * DEG], max_steps=1)
    msg = str(exc.value)
    assert "top of obstacle 'left'" in msg or "top of obstacle 'right'" in msg
    assert "every candidate direction" in msg


def test_start_inside_sb_needs_one_step():
    w = chamfer()
    plan = plan_reach(w, box(48, 30, 52, 40), GOAL, directions_rad=DIRS, max_steps=3)
    assert len(plan.steps) == 1 and plan.steps[0].termination == "stick"
    assert Point(50, 35).within(plan.steps[0].preimage.buffer(1e-6))


def test_bad_termination_argument():
    with pytest.raises(ValueError):
        plan_reach(chamfer(), START, GOAL, directions_rad=DIRS, max_steps=1, termination="x")


# --------------------------------------------------------------------------------------------
# No control error (a degenerate cone): one trajectory per start point

SQUARE = (("left", ((0, 0), (45, 0), (45, 30), (0, 30))),
          ("right", ((55, 0), (100, 0), (100, 30), (55, 30))),
          ("floor", ((45, 0), (55, 0), (55, 10), (45, 10))))
SQUARE_FLOOR = LineString([(45, 10), (55, 10)])


def square_hole(theta=0.0):
    return World((0, 0, 100, 80), SQUARE, 0.1, theta, 0.0)


def simulated_ends(w, start_points, u, nature="adversarial"):
    import numpy as np

    from mplan.runtime.compliant import simulate
    res = simulate(w, np.array(start_points, dtype=float), u, nature=nature, rng=0)
    return [Point(p) for p, stuck in zip(res.final_positions, res.stuck, strict=True) if stuck]


@pytest.mark.parametrize("theta_deg", [0.0, 1e-6])
def test_straight_down_into_the_square_hole_without_control_error(theta_deg):
    w = square_hole(theta_deg * DEG)
    plan = plan_reach(w, Point(50, 50), SQUARE_FLOOR, directions_rad=[270 * DEG], max_steps=1)
    assert len(plan.steps) == 1 and plan.steps[0].termination == "stick"
    # the one trajectory lands at (50, 10) and stops there: that is the whole stick set
    assert plan.steps[0].terminal_set.distance(Point(50, 10)) < 1e-9
    assert plan.steps[0].terminal_set.hausdorff_distance(Point(50, 10)) < 1e-9
    assert all(p.distance(Point(50, 10)) < 1e-6 for p in simulated_ends(w, [(50, 50)],
                                                                         270 * DEG))


@pytest.mark.parametrize("start,corner", [((45, 50), (45, 30)), ((55, 60), (55, 30))])
def test_a_start_point_on_a_corner_track_sticks_at_the_corner(start, corner):
    """A point straight above a block corner falls onto the corner (where it sticks): the
    forward projection follows that one track, not the faces on either side (exactly at the
    corner it may also slide down the wall below it, parallel to u, to the floor's corner)."""
    w = square_hole()
    T = stick_set(w, Point(start), 270 * DEG)
    assert T.distance(Point(corner)) < 1e-9
    assert T.difference(Point(corner).buffer(1e-6)).difference(SQUARE_FLOOR.boundary.buffer(
        1e-6)).is_empty  # nothing of the block tops or the floor's inside
    assert [p.distance(Point(corner)) < 1e-6 for p in simulated_ends(w, [start], 270 * DEG)] \
        == [True]
    with pytest.raises(NoPlan):
        plan_reach(w, Point(start), SQUARE_FLOOR, directions_rad=[270 * DEG], max_steps=1)


def named_edges(w, msg):
    from mplan.compiler.solvers.preimage import describe_edge
    return [e for e in w.edges if describe_edge(w, e) in msg]


@pytest.mark.parametrize("case", ["point", "box", "chamfer-box"])
def test_the_no_plan_reason_names_an_edge_the_start_set_really_sticks_on(case):
    """The reason "points of the start region can stick on E under every candidate direction"
    is checked by simulation: under each candidate, some start point ends stuck on E."""
    import numpy as np
    dirs = [270 * DEG, 265 * DEG]
    if case == "point":  # falls onto the floor of the hole, the goal is a block top
        w, start, goal = square_hole(), Point(50, 50), LineString([(55, 30), (100, 30)])
        pts = [(50, 50)]
    elif case == "box":
        w, start, goal = square_hole(), box(46, 40, 70, 50), SQUARE_FLOOR
        pts = [(x, 45) for x in np.linspace(46, 70, 49)]
    else:
        w, start, goal = chamfer(theta=0.0), START, GOAL
        pts = [(x, 46) for x in np.linspace(30, 70, 81)]
    with pytest.raises(NoPlan) as exc:
        plan_reach(w, start, goal, directions_rad=dirs, max_steps=1)
    msg = str(exc.value)
    assert "under every candidate direction" in msg
    named = named_edges(w, msg.split("under every candidate direction")[0])
    assert len(named) == 1, msg
    edge = named[0].segment()
    for u in dirs:
        assert any(edge.distance(p) < 1e-6 for p in simulated_ends(w, pts, u)), (u, msg)


SQUARE_PLAN = square_hole_plan(scene="sq", task="down")


def test_the_cli_plans_and_backprojects_the_square_hole_without_control_error(tmp_path):
    """The issue's reproduction: compile gave E700 and `backproject` missed the column."""
    import subprocess
    import sys

    import shapely
    src = tmp_path / "sq.plan"
    src.write_text(SQUARE_PLAN)
    cli = [sys.executable, "-m", "mplan.compiler.cli"]
    out = subprocess.run([*cli, "compile", str(src), "-o", str(tmp_path / "b")],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    assert (tmp_path / "b" / "down.py").is_file()
    bp = subprocess.run([*cli, "backproject", str(src), "--task", "down", "--direction", "270"],
                        capture_output=True, text=True, timeout=300)
    assert bp.returncode == 0, bp.stderr
    sb = shapely.from_wkt(bp.stdout.strip())
    assert sb.covers(box(45, 10, 55, 80)) and sb.area == pytest.approx(10 * 70)


@pytest.mark.parametrize("u_deg", [270, 250, 0, 90, 135])
def test_without_control_error_the_stick_set_of_a_box_is_where_its_points_stop(u_deg):
    """theta = 0, region start: the exact stick set against the stops of a dense grid of
    start points (every stop lies on it, and it has nothing farther than the grid spacing from
    some stop). Region starts were exact before the tracks too: this guards them."""
    import numpy as np
    from shapely.geometry import MultiPoint

    w = chamfer(theta=0.0)
    T = stick_set(w, START, u_deg * DEG)
    pts = [(x, y) for x in np.linspace(30, 70, 401) for y in (42, 46, 50)]
    ends = MultiPoint(simulated_ends(w, pts, u_deg * DEG, nature="random"))
    if T.is_empty:
        assert ends.is_empty
        return
    assert max(T.distance(p) for p in ends.geoms) < 1e-9
    assert T.hausdorff_distance(ends) < 0.2
