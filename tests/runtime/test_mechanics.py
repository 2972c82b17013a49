"""Mechanics and world geometry: values against the formulas of the model."""

import math

import pytest

from mplan.runtime.mechanics import (
    BREAK,
    SLIDE_BACKWARD,
    SLIDE_FORWARD,
    STICK,
    Arc,
    angular_distance,
    can_break_contact,
    can_stick_at_vertex,
    can_stick_on_edge,
    contact_mode,
    corner_reaction_cone,
    guaranteed_slide_direction,
    possible_slide_directions,
    pushes_into,
    sliding_velocity,
    sticking_edges,
    sticking_vertices,
    wrap_angle,
)
from mplan.runtime.world import World

DEG = math.pi / 180


def floor_edge(world):
    """The bounds' floor (normal +y)."""
    return next(e for e in world.edges if e.obstacle is None and abs(e.normal[1] - 1) < 1e-12)


def test_world_edges_normals_point_into_free_space_and_name_obstacles():
    w = World((0, 0, 10, 10), (("blk", ((4, 4), (6, 4), (6, 6), (4, 6))),))
    assert len(w.edges) == 8
    free = w.free_space
    for e in w.edges:
        mid = ((e.a[0] + e.b[0]) / 2, (e.a[1] + e.b[1]) / 2)
        inside = (mid[0] + 1e-3 * e.normal[0], mid[1] + 1e-3 * e.normal[1])
        outside = (mid[0] - 1e-3 * e.normal[0], mid[1] - 1e-3 * e.normal[1])
        from shapely.geometry import Point
        assert free.contains(Point(inside)) and not free.contains(Point(outside))
        assert e.tangent[0] * e.normal[1] - e.tangent[1] * e.normal[0] == pytest.approx(1.0)
    names = {e.obstacle for e in w.edges}
    assert names == {None, "blk"}
    kinds = sorted(v.kind for v in w.vertices)
    assert kinds == ["concave"] * 4 + ["convex"] * 4


def test_angles():
    assert wrap_angle(3 * math.pi) == pytest.approx(math.pi)
    assert angular_distance(10 * DEG, 350 * DEG) == pytest.approx(20 * DEG)
    assert Arc(0, 10 * DEG).meets(Arc(25 * DEG, 10 * DEG)) is False
    assert Arc(0, 10 * DEG).meets(Arc(19 * DEG, 10 * DEG)) is True


@pytest.mark.parametrize("alpha_deg", [0, 10, 30])
def test_contact_mode_on_floor(alpha_deg):
    w = World((0, 0, 10, 10))
    e = floor_edge(w)
    a = alpha_deg * DEG
    assert contact_mode(90 * DEG, e, a) == BREAK
    assert contact_mode(0.0, e, a) == SLIDE_FORWARD  # parallel: slides with v
    assert contact_mode(-90 * DEG, e, a) == STICK
    # just outside the friction cone slides in the direction of v's tangential part
    assert contact_mode(-90 * DEG + a + 1 * DEG, e, a) == SLIDE_FORWARD
    assert contact_mode(-90 * DEG - a - 1 * DEG, e, a) == SLIDE_BACKWARD
    assert contact_mode(-90 * DEG + a - 0.5 * DEG, e, a) == (STICK if alpha_deg else SLIDE_BACKWARD)


@pytest.mark.parametrize("v_deg", [-80, -60, -30, -10])
@pytest.mark.parametrize("mu", [0.0, 0.2, 0.7])
def test_sliding_velocity_is_generalized_damper(v_deg, mu):
    w = World((0, 0, 10, 10))
    e = floor_edge(w)
    v = v_deg * DEG
    vx, vy = math.cos(v), math.sin(v)
    expected = max(abs(vx) - mu * abs(vy), 0.0)
    sx, sy = sliding_velocity(v, e, math.atan(mu))
    assert sy == pytest.approx(0.0)
    assert sx == pytest.approx(expected)


@pytest.mark.parametrize("theta_deg,alpha_deg", [(5, 5), (10, 0), (20, 15)])
def test_edge_predicates_thresholds(theta_deg, alpha_deg):
    w = World((0, 0, 10, 10))
    e = floor_edge(w)  # -n points at -90 deg
    th, al = theta_deg * DEG, alpha_deg * DEG
    lim = th + al
    assert can_stick_on_edge(e, -90 * DEG + lim - 1e-6, th, al)
    assert not can_stick_on_edge(e, -90 * DEG + lim + 1e-6, th, al)
    # guaranteed slide toward +t (+x) iff beta - theta > alpha and beta + theta <= 90 deg
    beta = lim + 1 * DEG
    assert guaranteed_slide_direction(e, -90 * DEG + beta, th, al) == 1
    assert guaranteed_slide_direction(e, -90 * DEG - beta, th, al) == -1
    assert guaranteed_slide_direction(e, -90 * DEG, th, al) == 0
    assert guaranteed_slide_direction(e, -90 * DEG + (90 * DEG - th) + 1 * DEG, th, al) == 0
    assert possible_slide_directions(e, -90 * DEG, th, al) == ({1, -1} if th > al else set())
    assert possible_slide_directions(e, -90 * DEG + beta, th, al) == {1}
    assert pushes_into(e, -90 * DEG, th)
    assert not pushes_into(e, -th + 1 * DEG, th)
    assert can_break_contact(e, -th + 1 * DEG, th)
    assert not can_break_contact(e, -90 * DEG, th)


def test_both_slide_directions_imply_sticking():
    w = World((0, 0, 10, 10))
    e = floor_edge(w)
    for th in (2, 10, 30):
        for al in (0, 5, 20):
            for ub in range(-89, 90, 7):
                u = (-90 + ub) * DEG
                if possible_slide_directions(e, u, th * DEG, al * DEG) == {1, -1}:
                    assert can_stick_on_edge(e, u, th * DEG, al * DEG)


def test_concave_corner_holds_with_alpha_zero_although_neither_edge_can():
    # V-shaped floor: edges at +-38.7 deg, bottom corner at (50, 10)
    w = World((0, 0, 100, 100), (("v", ((0, 0), (100, 0), (100, 50), (50, 10), (0, 50))),),
              0.0, 5 * DEG, 0.0)
    corner = next(v for v in w.vertices if v.point == (50.0, 10.0))
    assert corner.kind == "concave"
    e_in, e_out = w.edges[corner.incoming], w.edges[corner.outgoing]
    th, al, u = 5 * DEG, 0.0, -90 * DEG
    assert not can_stick_on_edge(e_in, u, th, al)
    assert not can_stick_on_edge(e_out, u, th, al)
    assert can_stick_at_vertex(w, corner, u, th, al)
    hull = corner_reaction_cone(e_in, e_out, al)
    assert hull.contains(90 * DEG)
    assert hull.half_width == pytest.approx(abs(wrap_angle(e_in.normal_angle - e_out.normal_angle)) / 2)
    assert corner in sticking_vertices(w, u)
    assert e_in not in sticking_edges(w, u)
    # pushing sideways out of the V the corner does not hold
    assert not can_stick_at_vertex(w, corner, 0.0, th, al)


def test_convex_vertex_sticks_iff_an_incident_edge_can():
    w = World((0, 0, 10, 10), (("blk", ((4, 4), (6, 4), (6, 6), (4, 6))),), 0.1, 5 * DEG)
    top_left = next(v for v in w.vertices if v.point == (4.0, 6.0))
    assert top_left.kind == "convex"
    th, al = 5 * DEG, math.atan(0.1)
    for u_deg in range(0, 360, 15):
        u = u_deg * DEG
        e1, e2 = w.edges[top_left.incoming], w.edges[top_left.outgoing]
        assert can_stick_at_vertex(w, top_left, u, th, al) == (
            can_stick_on_edge(e1, u, th, al) or can_stick_on_edge(e2, u, th, al))


def test_friction_angle_and_tolerance():
    w = World((0, 0, 30, 40), friction_coefficient=1.0)
    assert w.friction_angle == pytest.approx(45 * DEG)
    assert w.tolerance == pytest.approx(50 * 1e-9)
