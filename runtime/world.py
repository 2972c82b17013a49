"""The plane world of a reach task: bounds, polygonal obstacles, friction, control and sensing error.

Plain data plus the derived free space and its boundary edges. Shared by the planner, the
verifier, the simulator and the interpreter, so it lives in the runtime (the bottom floor).
Angles are radians; lengths are in the scene's units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import shapely
from shapely.geometry import LineString, MultiPolygon, Polygon, box
from shapely.geometry.polygon import orient
from shapely.ops import unary_union

Point2 = tuple[float, float]

#: Geometric tolerance, as a fraction of the scene's size (the diagonal of the bounds).
RELATIVE_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Edge:
    """A directed edge of the free-space boundary; free space lies to its left.

    `normal` is the unit normal pointing into free space (out of the obstacle) and `tangent`
    the unit direction from `a` to `b`; `tangent` x `normal` = +1.
    """

    index: int
    a: Point2
    b: Point2
    normal: Point2
    tangent: Point2
    obstacle: str | None  # name of the obstacle it belongs to, None for the bounds

    @property
    def length(self) -> float:
        return math.hypot(self.b[0] - self.a[0], self.b[1] - self.a[1])

    @property
    def normal_angle(self) -> float:
        return math.atan2(self.normal[1], self.normal[0])

    def segment(self) -> LineString:
        return LineString([self.a, self.b])


@dataclass(frozen=True)
class Vertex:
    """A vertex of the free-space boundary between edge `incoming` and edge `outgoing`.

    `kind` is "concave" (a corner of free space whose interior angle is below 180 deg, both
    edges can push on the robot), "convex" (a convex obstacle vertex, free-space angle above
    180 deg) or "flat" (collinear edges).
    """

    point: Point2
    incoming: int
    outgoing: int
    kind: str


@dataclass(frozen=True)
class World:
    bounds: tuple[float, float, float, float]  # xmin, ymin, xmax, ymax
    obstacles: tuple[tuple[str, tuple[Point2, ...]], ...] = ()
    friction_coefficient: float = 0.0  # Coulomb mu
    control_error: float = 0.0  # half-angle theta of the cone of actual directions, radians
    sensing_error: float = 0.0  # radius epsilon of the sensing disc

    @property
    def friction_angle(self) -> float:
        """Half-angle alpha = atan(mu) of the friction cone."""
        return math.atan(self.friction_coefficient)

    @property
    def size(self) -> float:
        x0, y0, x1, y1 = self.bounds
        return math.hypot(x1 - x0, y1 - y0)

    @property
    def tolerance(self) -> float:
        return RELATIVE_TOLERANCE * max(self.size, 1.0)

    @cached_property
    def obstacle_union(self):
        polys = [Polygon(coords) for _, coords in self.obstacles]
        return unary_union([p.buffer(0) if not p.is_valid else p for p in polys])

    @cached_property
    def free_space(self) -> Polygon | MultiPolygon:
        """The closed bounds box minus the union of obstacles, normalised (CCW shells)."""
        free = box(*self.bounds).difference(self.obstacle_union)
        free = shapely.simplify(free, 0.0)  # drop collinear vertices left by the overlay
        if isinstance(free, Polygon):
            return orient(free, 1.0)
        polys = [orient(g, 1.0) for g in getattr(free, "geoms", []) if isinstance(g, Polygon)]
        return MultiPolygon(polys) if len(polys) != 1 else polys[0]

    @cached_property
    def _boundary(self) -> tuple[tuple[Edge, ...], tuple[Vertex, ...]]:
        free = self.free_space
        polys = [free] if isinstance(free, Polygon) else list(free.geoms)
        edges: list[Edge] = []
        vertices: list[Vertex] = []
        for poly in polys:
            if poly.is_empty:
                continue
            for ring in [poly.exterior, *poly.interiors]:
                coords = list(ring.coords)[:-1]
                first = len(edges)
                m = len(coords)
                for i in range(m):
                    a, b = coords[i], coords[(i + 1) % m]
                    dx, dy = b[0] - a[0], b[1] - a[1]
                    length = math.hypot(dx, dy)
                    if length <= self.tolerance:
                        continue
                    t = (dx / length, dy / length)
                    n = (-t[1], t[0])  # left of the direction of travel: into free space
                    edges.append(Edge(len(edges), (a[0], a[1]), (b[0], b[1]), n, t,
                                      self._owner(a, b)))
                k = len(edges) - first
                for j in range(k):
                    e_in, e_out = edges[first + j - 1 if j else first + k - 1], edges[first + j]
                    cross = e_in.tangent[0] * e_out.tangent[1] - e_in.tangent[1] * e_out.tangent[0]
                    kind = "concave" if cross > 1e-12 else "convex" if cross < -1e-12 else "flat"
                    vertices.append(Vertex(e_out.a, e_in.index, e_out.index, kind))
        return tuple(edges), tuple(vertices)

    def _owner(self, a: Point2, b: Point2) -> str | None:
        mid = LineString([a, b]).interpolate(0.5, normalized=True)
        best, best_d = None, self.tolerance * 10
        for name, coords in self.obstacles:
            d = Polygon(coords).exterior.distance(mid)
            if d <= best_d:
                best, best_d = name, d
        return best

    @property
    def edges(self) -> tuple[Edge, ...]:
        return self._boundary[0]

    @property
    def vertices(self) -> tuple[Vertex, ...]:
        return self._boundary[1]
