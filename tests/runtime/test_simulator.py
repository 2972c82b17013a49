import math

import numpy as np
import pytest
from shapely.geometry import LineString, Point, box

from mplan.runtime import MotionCommand, Program, Robot, Simulator, World, execute
from mplan.runtime.simulator import start_point

DOWN = -math.pi / 2


def reach(eps=0.3, theta=0.15, mu=0.3):
    w = World((0, 0, 10, 10), friction_coefficient=mu, control_error=theta, sensing_error=eps)
    goal = LineString([(1, 0), (9, 0)])
    return Program("floor", "reach", (MotionCommand(DOWN, "stick", goal, None),), world=w,
                   start=box(4, 6, 6, 8), goal=goal)


def test_simulator_is_a_robot_and_starts_in_the_start_region():
    prog = reach()
    for seed in range(20):
        sim = Simulator(prog, seed=seed)
        assert isinstance(sim, Robot)
        assert prog.start.covers(Point(sim.position))


def test_seeded_runs_are_reproducible_and_seeds_differ():
    prog = reach()
    runs = []
    for seed in (1, 1, 2):
        sim = Simulator(prog, nature="random", seed=seed)
        runs.append([sim.move(DOWN, 0.1).position for _ in range(30)] + [sim.position])
    assert runs[0] == runs[1]
    assert runs[0] != runs[2]


@pytest.mark.parametrize("nature", ["random", "extremes"])
def test_readings_within_sensing_error_and_motion_within_cone(nature):
    prog = reach(eps=0.3, theta=0.15, mu=0.3)
    sim = Simulator(prog, nature=nature, seed=4, start=(5.0, 9.0))
    errs = []
    for _ in range(40):
        p0 = sim.position
        r = sim.move(DOWN, 0.1)
        d = np.subtract(sim.position, p0)
        assert r.moving
        # a polyline of length 0.1 with every piece in the cone (directions may switch mid-interval)
        assert 0.1 * math.cos(0.15) - 1e-12 <= -d[1] <= np.hypot(*d) <= 0.1 + 1e-12
        assert abs(math.atan2(d[1], d[0]) - DOWN) <= 0.15 + 1e-9
        errs.append(math.dist(r.position, sim.position))
    assert max(errs) <= 0.3 + 1e-12
    if nature == "random":
        assert np.mean(errs) == pytest.approx(0.2, abs=0.05)  # E|e| = 2/3 eps for uniform in the disc


def test_extremes_nature_uses_only_cone_edges():
    sim = Simulator(reach(theta=0.2), nature="extremes", seed=0, start=(5.0, 9.0), switch_time=0.2)
    heads = set()
    for _ in range(40):
        p0 = sim.position
        sim.move(DOWN, 0.05)
        d = np.subtract(sim.position, p0)
        heads.add(round(math.atan2(d[1], d[0]) - DOWN, 6))
    assert all(abs(h) <= 0.2 + 1e-6 for h in heads)
    assert {-0.2, 0.2} <= heads  # intervals without a switch show the pure extremes


def test_adversarial_noise_points_toward_the_goal_with_full_norm():
    prog = reach(eps=0.3)
    sim = Simulator(prog, nature="adversarial", seed=0, start=(5.0, 5.0))
    r = sim.move(DOWN + 0.1, 0.1)
    assert math.dist(r.position, sim.position) == pytest.approx(0.3, rel=1e-6)
    assert r.position[1] < sim.position[1] - 0.29  # toward the floor goal


def test_adversarial_sticks_where_it_can_and_reports_not_moving():
    prog = reach(eps=0.1, theta=0.1, mu=0.2)
    sim = Simulator(prog, nature="adversarial", seed=0, start=(5.0, 0.5))
    readings = [sim.move(DOWN, 0.2) for _ in range(5)]
    assert sim.position[1] == pytest.approx(0.0)
    assert readings[-1].moving is False


@pytest.mark.parametrize("nature", ["random", "extremes", "adversarial"])
def test_execute_reach_program_on_simulator(nature):
    prog = reach()
    for seed in range(3):
        sim = Simulator(prog, nature=nature, seed=seed)
        result = execute(prog, sim, dt=0.1)
        assert result.goal_certain
        assert sim.position[1] == pytest.approx(0.0)
        assert result.final_istate.distance(Point(sim.position)) < 1e-6


def test_start_point_is_in_free_space_and_refuses_an_empty_region():
    w = World((0, 0, 10, 10), (("blk", ((0, 0), (10, 0), (10, 5), (0, 5))),))
    rng = np.random.default_rng(0)
    for _ in range(50):
        x, y = start_point(box(0, 0, 10, 10), rng, w)
        assert 5.0 <= y <= 10.0 and 0.0 <= x <= 10.0
    with pytest.raises(ValueError, match="empty start region"):
        start_point(box(1, 1, 2, 2), rng, w)  # inside the obstacle


def test_squeeze_simulation_uses_squeeze_physics():
    pytest.importorskip("mplan.runtime.squeeze_physics")
    rect = ((-1.0, -0.5), (1.0, -0.5), (1.0, 0.5), (-1.0, 0.5))
    from mplan.runtime import Squeeze

    prog = Program("rect", "squeeze", (Squeeze(0.0), Squeeze(math.pi / 4)), part=rect, period=math.pi,
                   final_orientations=(3 * math.pi / 4,))
    for seed in range(5):
        sim = Simulator(prog, seed=seed)
        result = execute(prog, sim)
        assert result.goal_certain
        assert math.remainder(sim.orientation - 3 * math.pi / 4, math.pi) == pytest.approx(0.0, abs=1e-4)
