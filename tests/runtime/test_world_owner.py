"""The owner of each free-space boundary edge (World.edges[i].obstacle), found for all edges at
once with an STRtree, against the one-edge-at-a-time definition it replaced: the obstacle whose
outline is nearest the edge's midpoint within 10 tolerances, the last declared on a tie, None
(the bounds) if there is none."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Polygon

from mplan.runtime.world import World

BOUNDS = (0.0, 0.0, 10.0, 10.0)


def reference_owner(world: World, a, b) -> str | None:
    """The old World._owner, kept as the definition: a scan over every obstacle."""
    mid = LineString([a, b]).interpolate(0.5, normalized=True)
    best, best_d = None, world.tolerance * 10
    for name, coords in world.obstacles:
        d = Polygon(coords).exterior.distance(mid)
        if d <= best_d:
            best, best_d = name, d
    return best


def assert_owners_match(world: World) -> None:
    edges = world.edges
    assert [e.index for e in edges] == list(range(len(edges)))
    assert [e.obstacle for e in edges] == [reference_owner(world, e.a, e.b) for e in edges]


def box_coords(x0, y0, x1, y1):
    return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))


# ---- scenes of disjoint obstacles: one shape strictly inside each chosen cell of a 5 x 5 grid
@st.composite
def shape_in_cell(draw, cx: int, cy: int):
    x0, y0 = 2.0 * cx + 0.1, 2.0 * cy + 0.1
    coord = st.floats(0.0, 1.8, allow_nan=False)
    if draw(st.booleans()):
        xs = sorted(draw(st.lists(coord, min_size=2, max_size=2, unique=True)))
        ys = sorted(draw(st.lists(coord, min_size=2, max_size=2, unique=True)))
        pts = box_coords(x0 + xs[0], y0 + ys[0], x0 + xs[1], y0 + ys[1])
    else:
        pts = tuple((x0 + draw(coord), y0 + draw(coord)) for _ in range(3))
    poly = Polygon(pts)
    if not poly.is_valid or poly.area < 1e-3:
        pts = box_coords(x0, y0, x0 + 1.0, y0 + 1.0)
    return pts


@st.composite
def disjoint_scene(draw):
    cells = draw(st.lists(st.tuples(st.integers(0, 4), st.integers(0, 4)),
                          min_size=1, max_size=8, unique=True))
    return tuple((f"o{i}", draw(shape_in_cell(cx, cy))) for i, (cx, cy) in enumerate(cells))


# ---- scenes of overlapping / touching obstacles: shapes on a half-unit grid (so shared edges,
# shared vertices, duplicates and obstacles on the bounds are common), some snapped to the bounds
grid = st.integers(0, 20).map(lambda k: k * 0.5)


@st.composite
def grid_shape(draw):
    kind = draw(st.sampled_from(["box", "triangle", "bound box", "pair"]))
    if kind in ("box", "bound box"):
        xs = sorted(draw(st.lists(grid, min_size=2, max_size=2, unique=True)))
        ys = sorted(draw(st.lists(grid, min_size=2, max_size=2, unique=True)))
        if kind == "bound box":  # stretched to one side of the bounds
            side = draw(st.integers(0, 3))
            xs[0] = 0.0 if side == 0 else xs[0]
            xs[1] = 10.0 if side == 1 else xs[1]
            ys[0] = 0.0 if side == 2 else ys[0]
            ys[1] = 10.0 if side == 3 else ys[1]
        return [box_coords(xs[0], ys[0], xs[1], ys[1])]
    if kind == "triangle":
        pts = tuple((draw(grid), draw(grid)) for _ in range(3))
        return [pts] if Polygon(pts).area > 0 else []
    # two triangles sharing an edge (a, b), one on each side of it
    a, b, c, d = ((draw(grid), draw(grid)) for _ in range(4))
    t1, t2 = (a, b, c), (b, a, d)
    if Polygon(t1).area == 0 or Polygon(t2).area == 0:
        return []
    return [t1, t2]


@st.composite
def overlapping_scene(draw):
    shapes = [s for group in draw(st.lists(grid_shape(), min_size=1, max_size=8)) for s in group]
    return tuple((f"o{i}", pts) for i, pts in enumerate(shapes))


@settings(max_examples=150, deadline=None)
@given(disjoint_scene())
def test_owners_of_disjoint_obstacles_match_the_scan(obstacles):
    assert_owners_match(World(BOUNDS, obstacles))


@settings(max_examples=300, deadline=None)
@given(overlapping_scene())
def test_owners_of_overlapping_and_touching_obstacles_match_the_scan(obstacles):
    assert_owners_match(World(BOUNDS, obstacles))


def test_owners_known_by_hand():
    # A on the floor, B touching A's right side below its top, C a copy of B: the part of
    # x = 1 above B is A's, B's and C's common outline goes to C (the last declared), the
    # floor under A and B is inside them, everything else is the bounds'.
    a = box_coords(0.0, 0.0, 1.0, 1.0)
    b = box_coords(1.0, 0.0, 2.0, 0.5)
    world = World(BOUNDS, (("A", a), ("B", b), ("C", b)))
    owners = {(e.a, e.b): e.obstacle for e in world.edges}
    assert owners[((0.0, 1.0), (1.0, 1.0))] == "A"
    assert owners[((1.0, 1.0), (1.0, 0.5))] == "A"
    assert owners[((2.0, 0.5), (2.0, 0.0))] == "C"
    assert owners[((1.0, 0.5), (2.0, 0.5))] == "C"
    assert owners[((10.0, 10.0), (0.0, 10.0))] is None
    assert sum(o is None for o in owners.values()) == 4
    assert len(owners) == 8
    assert_owners_match(world)


def test_no_obstacles_every_edge_is_the_bounds():
    world = World(BOUNDS)
    assert [e.obstacle for e in world.edges] == [None] * 4


def test_an_obstacle_within_reach_of_a_bounds_edge_owns_it():
    # A box 5 tolerances inside the right side of the bounds: the midpoint of that side is
    # off the box's envelope, yet within 10 tolerances of its outline, so the box owns it.
    world = World(BOUNDS)
    gap = 5 * world.tolerance
    world = World(BOUNDS, (("near", box_coords(9.0, 4.0, 10.0 - gap, 6.0)),))
    right = [e for e in world.edges if e.a[0] == e.b[0] == 10.0]
    assert [e.obstacle for e in right] == ["near"]
    assert_owners_match(world)
