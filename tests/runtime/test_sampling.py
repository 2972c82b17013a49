"""The one point sampler: where its points lie, how they are spread, and which random draws
make them (a seed must give the same start points to the verifier, the simulated robot and the
renderer as before the three samplers were one)."""

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import GeometryCollection, LineString, MultiPoint, Point, Polygon, box

from mplan.runtime.sampling import MAX_BATCHES, sample_points


def test_points_lie_in_polygons_lines_and_point_sets():
    rng = np.random.default_rng(0)
    g = box(0, 0, 1, 2)
    pts = sample_points(g, 500, rng)
    assert pts.shape == (500, 2) and all(g.covers(Point(p)) for p in pts)
    ln = LineString([(0, 0), (0, 5), (3, 5)])
    pts = sample_points(ln, 200, rng)
    assert all(ln.distance(Point(p)) < 1e-9 for p in pts)
    mp = MultiPoint([(1, 2), (3, 4)])
    pts = sample_points(mp, 100, rng)
    assert {tuple(p) for p in pts} == {(1.0, 2.0), (3.0, 4.0)}
    assert sample_points(GeometryCollection(), 5, rng).shape == (0, 2)


def test_area_wins_over_lines_and_points_in_a_mixed_geometry():
    rng = np.random.default_rng(1)
    g = GeometryCollection([LineString([(10, 10), (20, 10)]), box(0, 0, 1, 1), Point(50, 50)])
    pts = sample_points(g, 200, rng)
    assert np.all((pts >= 0) & (pts <= 1))


def test_uniform_by_area_and_by_length():
    rng = np.random.default_rng(2)
    # an L of two unit squares and one of area 2: a third of the points in the small square
    ell = shapely.union_all([box(0, 0, 1, 1), box(1, 0, 3, 1)])
    pts = sample_points(ell, 30000, rng)
    frac = np.mean(pts[:, 0] < 1)
    assert frac == pytest.approx(1 / 3, abs=0.01)  # 5 sigma is about 0.0136 / 1.6
    # a line of length 1 and one of length 3: a quarter of the points on the first
    lines = shapely.MultiLineString([[(0, 0), (1, 0)], [(0, 5), (3, 5)]])
    pts = sample_points(lines, 20000, rng)
    assert np.mean(pts[:, 1] == 0) == pytest.approx(0.25, abs=0.015)


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 40), st.integers(0, 2**32 - 1), st.sampled_from(["pairs", "axes"]),
       st.sampled_from([None, 7, 256]))
def test_the_draws_of_each_layout(n, seed, layout, batch):
    """Rejection from the bounding box, batch after batch, first n hits in order: recomputed
    here from the raw draws of the generator."""
    region = Polygon([(0, 0), (4, 0), (0, 3)])
    got = sample_points(region, n, np.random.default_rng(seed), layout=layout, batch=batch)
    m = max(4 * n, 64) if batch is None else batch
    rng = np.random.default_rng(seed)
    hits: list = []
    while len(hits) < n:
        if layout == "axes":
            xs, ys = rng.uniform(0, 4, m), rng.uniform(0, 3, m)
            cand = list(zip(xs, ys, strict=True))
        else:
            cand = [tuple(c) for c in rng.uniform((0, 0), (4, 3), size=(m, 2))]
        hits.extend(c for c in cand if 3 * c[0] + 4 * c[1] <= 12)
    assert np.array_equal(got, np.array(hits[:n]))


def test_a_sliver_is_filled_with_its_representative_point_after_the_last_batch():
    sliver = Polygon([(0, 0), (1, 1), (0, 1e-12)])  # area 5e-13 in a unit box
    rng = np.random.default_rng(0)
    pts = sample_points(sliver, 3, rng, batch=1)
    c = sliver.representative_point()
    assert np.array_equal(pts, np.repeat([[c.x, c.y]], 3, axis=0))
    assert rng.random() == np.random.default_rng(0).uniform(size=2 * MAX_BATCHES + 1)[-1]


def test_unknown_layout_is_refused():
    with pytest.raises(ValueError, match="layout"):
        sample_points(box(0, 0, 1, 1), 1, np.random.default_rng(0), layout="rows")
