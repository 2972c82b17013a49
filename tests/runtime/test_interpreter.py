import json
import math

import pytest
from shapely.geometry import LineString, Point, box

from mplan.runtime import (
    InconsistentReadings,
    MotionCommand,
    Program,
    Reading,
    StepTimeout,
    World,
    execute,
)
from tests.helpers.box_robot import BoxRobot

DOWN = -math.pi / 2


def world(eps):
    return World((0, 0, 10, 10), friction_coefficient=0.0, control_error=0.0, sensing_error=eps)


def sense_program(eps, start, subgoal):
    return Program("sense", "reach", (MotionCommand(DOWN, "sense", subgoal, None),),
                   world=world(eps), start=start, goal=subgoal)


def test_true_state_in_subgoal_is_not_enough_step_continues():
    subgoal = box(0, 0, 10, 3)
    robot = BoxRobot((5.0, 2.5))  # already inside the subgoal
    result = execute(sense_program(1.0, box(4, 2, 6, 8), subgoal), robot, dt=0.05)
    # the I-state only fits below y = 3 once the sensing disc about the reading does
    assert robot.moves > 5
    assert 1.9 < robot.position[1] < 2.0
    assert result.goal_certain
    assert result.final_istate.bounds[3] <= 3.0 + 1e-5


def test_misleading_reading_inside_goal_does_not_stop_the_step():
    eps = 1.0
    subgoal = box(0, 0, 10, 3)
    robot = BoxRobot((5.0, 6.0), noise=lambda p: (0.0, -0.95 * eps))  # readings pulled toward the goal
    events = []
    result = execute(sense_program(eps, box(4, 4, 6, 8), subgoal), robot, dt=0.05, trace=events.append)
    assert result.goal_certain
    assert robot.position[1] <= 3.0  # the true position is in the goal at termination
    # a naive "reading in the goal" rule would have stopped while the robot was outside it
    fooled = [(p, r) for p, r in robot.log if subgoal.covers(Point(r.position)) and not subgoal.covers(Point(p))]
    assert len(fooled) > 10
    # the interpreter never reported termination on those intervals
    intervals = [e for e in events if e["event"] == "interval"]
    assert len(intervals) == robot.moves
    assert [e["terminated"] for e in intervals].count(True) == 1 and intervals[-1]["terminated"]
    json.dumps(events)  # machine-readable trace


def test_stick_needs_the_robot_to_stop_even_when_istate_is_inside():
    subgoal = box(0, 0, 10, 5)  # the whole lower half: the I-state is inside it early on
    prog = Program("stick", "reach", (MotionCommand(DOWN, "stick", subgoal, None),),
                   world=world(0.2), start=box(4, 2, 6, 4), goal=subgoal)
    robot = BoxRobot((5.0, 3.0))
    result = execute(prog, robot, dt=0.1)
    assert robot.position == pytest.approx((5.0, 0.0))
    assert result.steps[0].moves == 31
    assert result.final_istate.bounds[3] == pytest.approx(0.0, abs=1e-5)


def test_stick_istate_not_inside_small_goal_times_out():
    goal = LineString([(4.8, 0), (5.2, 0)])  # smaller than the sensing disc: never certain
    prog = Program("tiny", "reach", (MotionCommand(DOWN, "stick", goal, None),),
                   world=world(0.5), start=box(4, 1, 6, 2), goal=goal)
    robot = BoxRobot((5.0, 1.0))
    with pytest.raises(StepTimeout, match="step 1 "):
        execute(prog, robot, dt=0.1, max_time=5.0)
    assert robot.moves == 50


class Circler:
    """Misbehaving robot: keeps moving around a circle whatever it is told."""

    def __init__(self):
        self.k = 0

    def move(self, direction, duration):
        self.k += 1
        a = self.k * duration / 1.0
        return Reading((5 + math.cos(a), 5 + math.sin(a)), True)

    def squeeze(self, angle):
        pass


class Teleporter:
    """Misbehaving robot: its readings jump across the box."""

    def __init__(self):
        self.k = 0

    def move(self, direction, duration):
        self.k += 1
        return Reading((5.0, 5.0) if self.k < 3 else (9.0, 9.0), True)

    def squeeze(self, angle):
        pass


class Frozen:
    """Misbehaving robot: reports it is not moving in free space (nothing can stick there)."""

    def move(self, direction, duration):
        return Reading((5.0, 5.0), False)

    def squeeze(self, angle):
        pass


def test_step_timeout_on_robot_that_never_arrives():
    prog = sense_program(0.5, box(3, 3, 7, 7), box(0, 0, 10, 1))
    with pytest.raises(StepTimeout):
        execute(prog, Circler(), dt=0.05, max_time=20.0)


def test_inconsistent_readings_on_teleporting_robot():
    prog = sense_program(0.5, box(3, 3, 7, 7), box(0, 0, 10, 1))
    with pytest.raises(InconsistentReadings, match="inconsistent"):
        execute(prog, Teleporter(), dt=0.05)


def test_inconsistent_readings_on_robot_stopped_where_it_cannot_stick():
    prog = sense_program(0.5, box(3, 3, 7, 7), box(0, 0, 10, 1))
    with pytest.raises(InconsistentReadings):
        execute(prog, Frozen(), dt=0.05)


def test_reading_outside_start_region_is_inconsistent():
    prog = sense_program(0.5, box(3, 3, 7, 7), box(0, 0, 10, 1))
    with pytest.raises(InconsistentReadings):
        execute(prog, BoxRobot((1.0, 9.0)), dt=0.05)


def test_two_step_program_with_reachable_sets():
    # step 1: down to the floor (stick); step 2: left to the bottom-left corner (stick). The
    # planner's reachable set for step 2 (the floor) is what rules out the left wall above the
    # corner, which the sensing disc alone cannot.
    w = world(0.3)
    floor = LineString([(0, 0), (10, 0)])
    corner = Point(0, 0)
    steps = (
        MotionCommand(DOWN, "stick", floor, box(3, 0, 7, 8)),
        MotionCommand(math.pi, "stick", corner.buffer(0.01), LineString([(0, 0), (7, 0)])),
    )
    prog = Program("two", "reach", steps, world=w, start=box(4, 5, 6, 7), goal=corner.buffer(0.01))
    robot = BoxRobot((5.5, 6.5))
    result = execute(prog, robot, dt=0.1)
    assert robot.position == pytest.approx((0.0, 0.0))
    assert result.goal_certain
    assert [s.moves for s in result.steps] == [66, 56]
    assert result.steps[1].istate.distance(corner) < 1e-5
    assert result.time == pytest.approx(12.2)


class StopsOnSecondStep(BoxRobot):
    """Moves honestly down, then claims to be stuck on the floor while pushed left (frictionless
    floor: it cannot stick there)."""

    def move(self, direction, duration):
        if direction == math.pi:
            return Reading(self.position, False)
        return super().move(direction, duration)


def test_errors_and_traces_number_steps_from_one():
    floor = LineString([(0, 0), (10, 0)])
    steps = (MotionCommand(DOWN, "stick", floor, box(3, 0, 7, 8)),
             MotionCommand(math.pi, "stick", Point(0, 0).buffer(0.01), LineString([(0, 0), (7, 0)])))
    prog = Program("two", "reach", steps, world=world(0.3), start=box(4, 5, 6, 7),
                   goal=Point(0, 0).buffer(0.01))
    events = []
    with pytest.raises(InconsistentReadings, match=r"^step 2 at t="):
        execute(prog, StopsOnSecondStep((5.5, 6.5)), dt=0.1, trace=events.append)
    starts = [e["step"] for e in events if e["event"] == "step_start"]
    assert starts == [1, 2]
    assert {e["step"] for e in events if e["event"] == "interval"} == {1}  # step 2 fails at once
