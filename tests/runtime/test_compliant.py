import math

import numpy as np
import pytest
from shapely.geometry import LineString, Point

from mplan.runtime.compliant import (
    CompliantState,
    Contact,
    advance,
    locate_contact,
    ray_cast,
    simulate,
    sticking_geometry,
)
from mplan.runtime.world import World

DEG = math.pi / 180


def box(mu=0.0, theta=0.0, eps=0.0, obstacles=()):
    return World((0, 0, 10, 10), obstacles, friction_coefficient=mu, control_error=theta, sensing_error=eps)


BLOCK = (("blk", ((4, 4), (6, 4), (6, 6), (4, 6))),)


def test_free_move_covers_distance_equal_to_duration():
    w = box()
    p, moved, c = advance(w, (1.0, 2.0), None, 30 * DEG, 2.5)
    assert moved and c is None
    assert p == pytest.approx((1 + 2.5 * math.cos(30 * DEG), 2 + 2.5 * math.sin(30 * DEG)), abs=1e-12)


def test_ray_cast_hits_block_face():
    w = box(obstacles=BLOCK)
    s, eidx, t = ray_cast(w, (1.0, 5.0), 0.0)
    assert s == pytest.approx(3.0)
    e = w.edges[eidx]
    assert e.normal == pytest.approx((-1.0, 0.0))
    assert t == pytest.approx(0.5)


def test_hitting_a_wall_then_sliding_frictionless_at_sin_speed():
    w = box()
    # From (5, 1) at -60 deg: reaches the floor after 1/sin(60) and then slides at cos(60)... the
    # angle to the wall is 30 deg, so the tangential speed is sin(30 deg) of the push's angle from -n.
    u = -60 * DEG
    t_hit = 1.0 / math.sin(60 * DEG)
    p, moved, c = advance(w, (5.0, 1.0), None, u, t_hit + 2.0)
    x_hit = 5.0 + math.cos(60 * DEG) * t_hit
    assert c == Contact("edge", c.index) and w.edges[c.index].normal == pytest.approx((0.0, 1.0))
    # angle between v and -n is 30 deg: speed sin(30 deg) = 0.5
    assert p == pytest.approx((x_hit + 2.0 * math.sin(30 * DEG), 0.0), abs=1e-9)


@pytest.mark.parametrize("beta_deg", [10.0, 45.0, 80.0])
def test_frictionless_slide_speed_is_sin_of_angle_to_normal(beta_deg):
    w = box()
    v = -90 * DEG + beta_deg * DEG  # beta from -n toward +x
    p, moved, _ = advance(w, (5.0, 0.0), None, v, 1.0)
    assert moved
    assert p[0] - 5.0 == pytest.approx(math.sin(beta_deg * DEG), abs=1e-12)
    assert p[1] == 0.0


@pytest.mark.parametrize("mu", [0.2, 0.5])
def test_friction_slide_speed_is_vt_minus_mu_vn(mu):
    w = box(mu=mu)
    beta = 60 * DEG  # outside the friction cone (atan(0.5) = 26.6 deg)
    p, moved, _ = advance(w, (5.0, 0.0), None, -math.pi / 2 + beta, 2.0)
    expected = 2.0 * (math.sin(beta) - mu * math.cos(beta))
    assert moved
    assert p[0] - 5.0 == pytest.approx(expected, abs=1e-12)


def test_sticks_inside_friction_cone_and_slides_outside():
    w = box(mu=0.5)  # alpha = 26.57 deg
    p, moved, c = advance(w, (5.0, 0.0), None, -math.pi / 2 + 20 * DEG, 1.0)
    assert not moved and p == (5.0, 0.0)
    p, moved, c = advance(w, (5.0, 0.0), None, -math.pi / 2 + 30 * DEG, 1.0)
    assert moved and p[0] == pytest.approx(5.0 + math.sin(30 * DEG) - 0.5 * math.cos(30 * DEG))


def test_breaking_contact_moves_freely():
    w = box(mu=1.0)
    p, moved, c = advance(w, (5.0, 0.0), None, 45 * DEG, 1.0)
    assert c is None and p == pytest.approx((5 + math.sqrt(0.5), math.sqrt(0.5)))


def test_concave_corner_holds_frictionless_robot_when_neither_edge_alone_sticks():
    w = box(mu=0.0)
    v = -135 * DEG  # into the bottom-left corner
    # neither edge alone can hold it: it slides along the floor toward the corner...
    p, moved, c = advance(w, (3.0, 0.0), None, v, 1.0)
    assert moved and p[0] == pytest.approx(3.0 - math.sin(45 * DEG))
    # ... and at the corner it stops for good.
    p, moved, c = advance(w, (3.0, 0.0), None, v, 10.0)
    assert p == pytest.approx((0.0, 0.0), abs=1e-12)
    assert c.kind == "vertex" and w.vertices[c.index].kind == "concave"
    p2, moved2, c2 = advance(w, p, c, v, 1.0)
    assert not moved2 and p2 == p


def test_concave_corner_releases_along_favoured_edge():
    w = box(mu=0.0)
    v = -80 * DEG  # pointing down and slightly right: leaves the corner along the floor
    p, moved, c = advance(w, (0.0, 0.0), None, v, 1.0)
    assert moved and p == pytest.approx((math.sin(10 * DEG), 0.0), abs=1e-12)


def test_convex_vertex_falls_off_the_top_of_a_block():
    w = box(obstacles=BLOCK)
    # slide along the top of the block to the right, then fall off past its top-right corner
    v = -60 * DEG
    p, moved, c = advance(w, (5.0, 6.0), None, v, 2.0 + 3.0)
    # reaches (6, 6) after 1/sin(30)=2 time units, then flies freely for 3
    assert c is None
    assert p == pytest.approx((6 + 3 * math.cos(v), 6 + 3 * math.sin(v)), abs=1e-9)


def test_convex_vertex_pushing_into_the_corner_slides_down_the_side():
    w = box(obstacles=BLOCK)
    v = -135 * DEG  # at the top-right corner (6, 6), pushing down-left into the block
    p, moved, c = advance(w, (6.0, 6.0), None, v, 1.0)
    # both faces are candidates, each at speed sin(45 deg); motion continues along one face
    assert moved
    assert (p[1] == pytest.approx(6.0) and p[0] < 6) or (p[0] == pytest.approx(6.0) and p[1] < 6)
    assert math.hypot(p[0] - 6, p[1] - 6) == pytest.approx(math.sin(45 * DEG))


def test_locate_contact():
    w = box(obstacles=BLOCK)
    assert locate_contact(w, (5.0, 5.0)) is None
    assert locate_contact(w, (0.0, 3.0)).kind == "edge"
    assert locate_contact(w, (4.0, 4.0)).kind == "vertex"
    assert locate_contact(w, (5.0, 7.0)) is None


def test_compliant_state_steps():
    w = box()
    s = CompliantState((5.0, 2.0))
    assert s.step(w, -math.pi / 2, 1.5)
    assert s.position == pytest.approx((5.0, 0.5))
    assert s.step(w, -math.pi / 2, 1.5)
    assert s.position == pytest.approx((5.0, 0.0)) and s.contact.kind == "edge"
    assert not s.step(w, -math.pi / 2, 1.0)
    assert s.time == pytest.approx(4.0)


def test_sticking_geometry_box():
    w = box(mu=0.1, theta=0.05)
    g = sticking_geometry(w, -math.pi / 2)
    assert g.covers(LineString([(0, 0), (10, 0)]))
    assert not g.intersects(Point(0, 5)) and not g.intersects(Point(5, 10))
    # the bottom corners hold too (they lie on the floor)
    assert g.intersects(Point(0, 0)) and g.intersects(Point(10, 0))


def test_simulate_random_stays_in_cone_statistics():
    w = box(theta=10 * DEG)
    starts = np.tile([[5.0, 9.0]], (400, 1))
    r = simulate(w, starts, -math.pi / 2, nature="random", rng=7, max_time=4.0)
    d = r.final_positions - starts
    ang = np.degrees(np.arctan2(d[:, 1], d[:, 0])) + 90.0
    assert np.all(np.abs(ang) <= 10.0 + 1e-9)
    assert np.allclose(np.hypot(d[:, 0], d[:, 1]) <= 4.0 + 1e-9, True)
    # averaging over switches pulls the net direction toward u: mean near 0, spread well inside
    assert abs(ang.mean()) < 1.0
    assert 0.5 < ang.std() < 6.0
    assert not r.stuck.any() and np.allclose(r.times, 4.0)


def test_simulate_extremes_and_reproducible():
    w = box(theta=10 * DEG)
    starts = np.tile([[5.0, 9.0]], (50, 1))
    a = simulate(w, starts, -math.pi / 2, nature="extremes", rng=3, max_time=2.0, record_paths=True)
    b = simulate(w, starts, -math.pi / 2, nature="extremes", rng=3, max_time=2.0, record_paths=True)
    assert np.array_equal(a.final_positions, b.final_positions)
    # each path segment's heading is one of the two extremes
    for path in a.paths:
        d = np.diff(path, axis=0)
        d = d[np.hypot(d[:, 0], d[:, 1]) > 1e-9]
        heading = np.degrees(np.arctan2(d[:, 1], d[:, 0])) + 90.0
        assert np.allclose(np.abs(heading), 10.0)


def test_simulate_adversarial_sticks_wherever_possible():
    w = box(mu=0.0, theta=5 * DEG, obstacles=BLOCK)
    starts = np.array([[5.0, 9.0], [1.0, 9.0], [9.0, 9.0]])
    r = simulate(w, starts, -math.pi / 2, nature="adversarial", rng=0)
    assert r.stuck.all()
    assert r.final_positions[0, 1] == pytest.approx(6.0)  # on top of the block
    assert r.final_positions[1, 1] == pytest.approx(0.0) and r.final_positions[2, 1] == pytest.approx(0.0)
    assert 9.0 - 1e-9 <= r.times[1] <= 9.0 / math.cos(5 * DEG) + 1e-9


def test_simulate_stop_set():
    w = box(theta=0.0)
    stop = LineString([(0, 3), (10, 3)])
    r = simulate(w, np.array([[5.0, 9.0]]), -math.pi / 2, nature="random", rng=0, stop=stop)
    assert r.touched[0] and not r.stuck[0]
    assert r.final_positions[0] == pytest.approx((5.0, 3.0), abs=1e-6)
    assert r.times[0] == pytest.approx(6.0, abs=1e-6)


def test_random_nature_frictionless_floor_random_walk_sticks_only_in_corners():
    w = box(mu=0.0, theta=20 * DEG)
    starts = np.tile([[1.0, 0.5]], (60, 1))
    r = simulate(w, starts, -math.pi / 2, nature="random", rng=11, max_time=200.0)
    ended = r.stuck
    assert ended.sum() > 30
    fp = r.final_positions[ended]
    assert np.all(np.isclose(fp[:, 1], 0.0))
    assert np.all(np.isclose(fp[:, 0], 0.0) | np.isclose(fp[:, 0], 10.0))


def test_unknown_nature_rejected():
    with pytest.raises(ValueError):
        simulate(box(), np.zeros((1, 2)) + 5, 0.0, nature="kind")
