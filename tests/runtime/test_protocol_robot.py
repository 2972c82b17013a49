"""`execute` drives a robot written here with its own simple physics (not the Simulator)."""

import math

import pytest
from shapely.geometry import LineString, box

from mplan.runtime import MotionCommand, Program, Robot, Squeeze, World, execute
from tests.helpers.box_robot import BoxRobot

DEG = math.pi / 180
ATAN_HALF = math.atan(0.5)  # diagonal of the 2x1 rectangle: the diameter function's maxima


class RectangleSqueezer:
    """Squeezes a 2x1 rectangle by hand-derived physics.

    With psi the squeeze direction in the part frame (angle - orientation), the width along psi
    is 2|cos psi| + |sin psi|, with local minima at psi = 0 and pi/2 (mod pi) and maxima at the
    diagonals psi = +-atan(1/2). A frictionless squeeze rotates the part to the local minimum
    of the width in its basin: psi in (-atan(1/2), atan(1/2)) -> 0, otherwise -> pi/2.
    """

    def __init__(self, orientation):
        self.orientation = orientation
        self.squeezes = []

    def move(self, direction, duration):  # pragma: no cover - not used by squeeze programs
        raise AssertionError("a squeeze program must not move the robot")

    def squeeze(self, angle):
        self.squeezes.append(angle)
        psi = math.remainder(angle - self.orientation, math.pi)  # in [-pi/2, pi/2]
        final_psi = 0.0 if abs(psi) < ATAN_HALF else math.pi / 2
        self.orientation = angle - final_psi


RECT = ((-1.0, -0.5), (1.0, -0.5), (1.0, 0.5), (-1.0, 0.5))


def squeeze_program():
    # After squeezing at 0: orientation in {0, -pi/2} = {0, pi/2} mod pi. Squeezing at 45 deg:
    # from 0, psi = 45 deg > atan(1/2) = 26.6 deg -> pi/2, orientation 45 - 90 = -45 deg;
    # from 90 deg, psi = -45 deg -> pi/2 (mod pi), orientation -45 deg. So {-45 deg} = {135 deg}.
    return Program("rect", "squeeze", (Squeeze(0.0), Squeeze(45 * DEG)), part=RECT,
                   period=math.pi, final_orientations=(135 * DEG,))


@pytest.mark.parametrize("start_deg", [0.0, 13.0, 40.0, 90.0, 117.0, 200.0, 333.0])
def test_squeeze_program_on_hand_written_robot(start_deg):
    robot = RectangleSqueezer(start_deg * DEG)
    assert isinstance(robot, Robot)
    events = []
    result = execute(squeeze_program(), robot, trace=events.append)
    assert robot.squeezes == [0.0, 45 * DEG]
    assert result.goal_certain
    assert len(result.final_istate) == 1
    assert result.final_istate[0] == pytest.approx(135 * DEG, abs=1e-4)
    # the robot's true orientation is in the final I-state, mod pi
    assert math.remainder(robot.orientation - 135 * DEG, math.pi) == pytest.approx(0.0, abs=1e-9)
    assert [e["event"] for e in events] == ["squeeze", "squeeze", "done"]


def box_world(eps=0.5):
    return World((0, 0, 10, 10), friction_coefficient=0.0, control_error=0.0, sensing_error=eps)


def reach_program(eps=0.5):
    goal, start = LineString([(2, 0), (8, 0)]), box(4, 5, 6, 8)
    w = box_world(eps)
    return Program("floor", "reach", (MotionCommand(-math.pi / 2, "stick", goal, None),),
                   world=w, start=start, goal=goal)


def test_reach_program_one_stick_step_down():
    robot = BoxRobot((5.0, 6.0))
    result = execute(reach_program(), robot, dt=0.1)
    assert robot.position == pytest.approx((5.0, 0.0))
    assert result.goal_certain
    step = result.steps[0]
    # 6 units at unit speed is 60 intervals, plus one interval to report "not moving"
    assert step.moves == 61
    assert step.time == pytest.approx(6.1)
    assert step.istate.bounds[1] == pytest.approx(0.0, abs=1e-5)
    assert step.istate.bounds[3] == pytest.approx(0.0, abs=1e-5)
    assert step.istate.bounds[0] >= 4.49 and step.istate.bounds[2] <= 5.51


def test_reach_program_round_trips_through_literal():
    prog = reach_program()
    lit = prog.to_literal()
    again = Program.from_literal(eval(repr(lit)))  # what a generated script does
    assert again.to_literal() == lit
    robot = BoxRobot((4.2, 7.3))
    result = execute(again, robot, dt=0.1)
    assert result.goal_certain and robot.position[1] == 0.0


def test_squeeze_program_literal_round_trip_and_degrees_fallback():
    prog = squeeze_program()
    lit = prog.to_literal()
    assert lit["steps"][1] == {"op": "squeeze", "angle_deg": pytest.approx(45.0), "angle_rad": 45 * DEG}
    assert lit["final_orientations_deg"] == [pytest.approx(135.0)]
    assert Program.from_literal(eval(repr(lit))) == prog
    # a hand-written literal with degrees only
    hand = {"task": "rect", "kind": "squeeze", "steps": [{"op": "squeeze", "angle_deg": 0},
                                                        {"op": "squeeze", "angle_deg": 45}],
            "part": [list(p) for p in RECT], "period_deg": 180, "final_orientations_deg": [135]}
    again = Program.from_literal(hand)
    assert again.period == pytest.approx(math.pi)
    assert [s.angle for s in again.steps] == [0.0, pytest.approx(45 * DEG)]
    result = execute(again, RectangleSqueezer(0.3))
    assert result.goal_certain
    with pytest.raises(ValueError):
        Program.from_literal({**hand, "format": "other/9"})
