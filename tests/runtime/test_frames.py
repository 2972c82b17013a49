"""The local frame of a world and its one tolerance: exact translation, same geometry, same
decisions, at any offset and scale within the precision limit."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Point

from mplan.runtime.istate import PositionIState
from mplan.runtime.robot import Reading
from mplan.runtime.world import (
    LOCAL_FRAME_RATIO,
    MAX_RELATIVE_TOLERANCE,
    RELATIVE_TOLERANCE,
    World,
    frame_origin,
)

BOX = ((0.0, 0.0), (44.0, 0.0), (44.0, 20.0), (40.0, 30.0), (0.0, 30.0))

offsets = st.one_of(st.just(0.0), st.floats(-1e10, 1e10, allow_nan=False))
scales = st.sampled_from([1e-9, 1e-6, 1e-3, 1.0, 7.5, 1e3, 1e6])


def _world(scale, ox, oy):
    pts = tuple((x * scale + ox, y * scale + oy) for x, y in BOX)
    return World((ox, oy, 100 * scale + ox, 80 * scale + oy), (("left", pts),), 0.1, 0.1, 0.5 * scale)


@settings(max_examples=150, deadline=None)
@given(scales, offsets, offsets)
def test_translation_into_the_frame_is_exact(scale, ox, oy):
    w = _world(scale, ox, oy)
    loc = w.localized()
    for (name, a), (_, b) in zip(w.obstacles, loc.obstacles, strict=True):
        assert [(x + loc.origin[0], y + loc.origin[1]) for x, y in b] == list(a), name
    if max(abs(ox), abs(oy)) + 100 * scale <= LOCAL_FRAME_RATIO * w.size:
        assert loc is w  # a scene near the origin keeps its coordinates


@settings(max_examples=150, deadline=None)
@given(scales, offsets, offsets)
def test_tolerance_is_relative_and_covers_the_float_resolution(scale, ox, oy):
    w = _world(scale, ox, oy).localized()
    # the size of the bounds as given (their coordinates are rounded at the offset)
    size = math.hypot((100 * scale + ox) - ox, (80 * scale + oy) - oy)
    assert w.size == size
    magnitude = max(abs(ox), abs(oy), abs(ox + 100 * scale), abs(oy + 80 * scale))
    assert w.tolerance >= RELATIVE_TOLERANCE * w.size
    assert w.tolerance >= 16 * math.ulp(magnitude) * (1 - 1e-15)
    if w.tolerance <= MAX_RELATIVE_TOLERANCE * w.size:  # plannable: same free space, relatively
        # equal up to the rounding of the input coordinates (a few ulps of the offset)
        assert math.isclose(w.free_space.area, (100 * 80 - 44 * 30 + 0.5 * 4 * 10) * scale ** 2,
                            rel_tol=max(1e-12, 100 * w.tolerance / w.size))
        assert len(w.edges) == len(World((0, 0, 100, 80), (("left", BOX),)).edges)


@settings(max_examples=60, deadline=None)
@given(st.sampled_from([0.0, 1e6, 1e9, -3e9]))
def test_istate_takes_readings_in_world_coordinates(offset):
    w = _world(1.0, offset, offset).localized()
    start = w.to_local(Point(offset + 50, offset + 60).buffer(1))
    s = PositionIState.initial(w, start)
    reading = Reading((offset + 50.2, offset + 60.1), True)
    after = s.update(reading, 0.1, -math.pi / 2)
    assert not after.is_empty
    assert after.region.distance(Point(w.to_local_xy(reading.position))) <= w.sensing_error
    far = Reading((offset + 90.0, offset + 60.0), True)
    assert s.update(far, 0.1, -math.pi / 2).is_empty


def test_frame_origin_is_a_multiple_of_a_power_of_two_above_the_size():
    ox, oy = frame_origin((1e9, 2e9, 1e9 + 100, 2e9 + 80))
    assert ox % 128 == 0 and oy % 128 == 0
    assert abs(ox - (1e9 + 50)) <= 64 and abs(oy - (2e9 + 40)) <= 64


def test_simulator_reports_world_coordinates_and_moves_in_the_local_frame():
    from mplan.runtime.simulator import Simulator

    w = _world(1.0, 1e9, 1e9).localized()
    assert w.origin != (0.0, 0.0)
    sim = Simulator(w, nature="random", seed=2, start=(50.0 - (w.origin[0] - 1e9), 60.0 - (w.origin[1] - 1e9)))
    for _ in range(20):
        before = sim.position
        r = sim.move(-math.pi / 2, 0.5)
        local = w.to_local_xy(r.position)
        assert math.dist(local, sim.position) <= w.sensing_error + 1e-6  # noise only
        assert math.dist(before, sim.position) <= 0.5 + 1e-9  # unit speed, local units
