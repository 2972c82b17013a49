"""Forward projections and stick sets: formulas and the simulator."""

import math

import numpy as np
import pytest
from shapely.geometry import LineString, Point, box

from mplan.compiler.solvers.forward import ForwardProjection, forward_projection, stick_set
from mplan.runtime.compliant import simulate
from mplan.runtime.world import World
from tests.helpers.chamfer_scene import DEG, chamfer

DOWN = -math.pi / 2



@pytest.mark.parametrize("theta_deg", [4, 10, 20])
def test_free_fall_onto_a_floor_that_holds(theta_deg):
    th = theta_deg * DEG
    al = th + 2 * DEG  # no sliding on the floor: the robot stays where it lands
    w = World((0, 0, 100, 100), (), math.tan(al), th, 0.0)
    x0, x1, y0, y1 = 40.0, 60.0, 20.0, 30.0
    fp = forward_projection(w, box(x0, y0, x1, y1), DOWN)
    assert isinstance(fp, ForwardProjection)
    spread = y1 * math.tan(th)
    # the trapezoid from the top of the box to the floor
    assert fp.region.area == pytest.approx(y1 * ((x1 - x0) + spread), rel=1e-6)
    expected = LineString([(x0 - spread, 0), (x1 + spread, 0)])
    assert fp.sticking.symmetric_difference(expected).length == pytest.approx(0, abs=1e-5)
    assert stick_set(w, box(x0, y0, x1, y1), DOWN).equals(fp.sticking)


def test_sliding_floor_spreads_to_the_corners():
    th = 10 * DEG
    w = World((0, 0, 100, 100), (), 0.0, th, 0.0)  # alpha < theta: slides both ways
    fp = forward_projection(w, box(40, 20, 60, 30), DOWN)
    assert fp.sticking.buffer(1e-6).covers(LineString([(0, 0), (100, 0)]))


def test_stick_set_of_the_chamfered_hole_moving_left():
    w = chamfer()
    T = stick_set(w, box(30, 42, 70, 50), math.pi)
    # theta > alpha: nature can slide the robot along the wall x = 0 up to the ceiling corner
    # and down to the block's corner
    assert T.symmetric_difference(LineString([(0, 30), (0, 80)])).length < 1e-5
    w5 = chamfer(mu=0.5)
    T5 = stick_set(w5, box(30, 42, 70, 50), math.pi)
    lo, hi = 42 - 70 * math.tan(8 * DEG), 50 + 70 * math.tan(8 * DEG)
    assert T5.symmetric_difference(LineString([(0, lo), (0, hi)])).length < 1e-5


def test_concave_corner_is_in_the_stick_set():
    w = World((0, 0, 100, 100), (("v", ((0, 0), (100, 0), (100, 50), (50, 10), (0, 50))),),
              0.0, 5 * DEG, 0.0)
    T = stick_set(w, box(60, 60, 70, 70), DOWN)
    assert T.distance(Point(50, 10)) < 1e-9
    # no wall segment of the V can hold the robot (alpha = 0, walls at 38.7 deg)
    assert T.length == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("direction_deg", [270, 300, 180, 45])
def test_simulated_runs_stay_in_the_forward_projection(direction_deg):
    w = chamfer()
    u = direction_deg * DEG
    start = box(30, 42, 70, 50)
    fp = forward_projection(w, start, u)
    reach = fp.reachable.buffer(1e-6)
    sticks = fp.sticking.buffer(1e-6)
    rng = np.random.default_rng(direction_deg)
    pts = rng.uniform((30, 42), (70, 50), size=(60, 2))
    for nature in ("random", "extremes", "adversarial"):
        res = simulate(w, pts, u, nature=nature, rng=rng, record_paths=True)
        for path, fin, stuck in zip(res.paths, res.final_positions, res.stuck, strict=True):
            assert reach.covers(LineString(path)) if len(path) > 1 else True
            if stuck:
                assert sticks.covers(Point(fin))


def test_forward_from_wall_segment_and_corner_points():
    w = chamfer()
    T = stick_set(w, LineString([(0, 30), (0, 80)]), 300 * DEG)
    assert T.distance(Point(56, 5)) < 1e-9
    assert T.buffer(1e-6).covers(Point(56, 5))
    T2 = stick_set(w, Point(0, 80), 300 * DEG)
    assert T2.buffer(1e-6).covers(Point(56, 5)) and T2.length == 0
