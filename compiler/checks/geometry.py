"""Geometry: polygons are simple with area; obstacles, starts and goals sit where they must."""

from __future__ import annotations

import math

from shapely.geometry import LinearRing, LineString, Polygon
from shapely.validation import explain_validity

from ..diagnostics import Diagnostic
from ..geometry import scene_world, shape_geometry
from ..model import BoxShape, DiscShape, GoalEdge, GoalRegion, PlanFile, PointShape, PolygonShape
from . import Rule, rule
from .values import shapes

#: Tolerance for geometric tests, relative to the size of the thing tested.
RELATIVE_TOLERANCE = 1e-9


def polygon_problem(coords) -> tuple[str, str] | None:
    """(code, message) for a polygon that is not a simple polygon with area, else None."""
    distinct = []
    for c in coords:
        if not distinct or c != distinct[-1]:
            distinct.append(c)
    if len(distinct) > 1 and distinct[0] == distinct[-1]:
        distinct.pop()
    if len(set(distinct)) < 3:
        n = len(set(distinct))
        return "E400", f"has {n} distinct vert{'ex' if n == 1 else 'ices'}; a polygon needs at least 3"
    if not all(math.isfinite(v) for c in distinct for v in c):
        return "E401", "has a vertex that is not a finite number"
    # Collinear vertices: every vertex on the line through the first and the farthest one.
    # (Not the area: a symmetric bow tie has zero signed area but is self-intersecting.)
    x0, y0 = distinct[0]
    far = max(distinct, key=lambda c: math.dist(c, distinct[0]))
    dx, dy = far[0] - x0, far[1] - y0
    size = math.hypot(dx, dy) or 1.0
    if all(abs(dx * (y - y0) - dy * (x - x0)) <= RELATIVE_TOLERANCE * size * size
           for x, y in distinct):
        return "E401", "has zero area (its vertices are collinear)"
    if not LinearRing(distinct).is_simple:
        return "E402", "intersects itself (two of its edges cross or overlap)"
    poly = Polygon(distinct)
    if not poly.is_valid:
        why = explain_validity(poly)
        return "E402", f"intersects itself ({why.split('[')[0].strip().lower()})"
    if abs(poly.area) <= RELATIVE_TOLERANCE * size * size:
        return "E401", "has zero area"
    return None


def _scale(coords) -> float:
    xs = [c[0] for c in coords]
    ys = [c[1] for c in coords]
    return max(max(xs) - min(xs), max(ys) - min(ys), 1.0)


@rule
class Polygons(Rule):
    codes = ("E400", "E401", "E402", "W403")

    def check(self, plan: PlanFile):
        for shape, what in shapes(plan):
            if not isinstance(shape, PolygonShape):
                continue
            pts = shape.points
            for prev, cur in zip(pts, pts[1:], strict=False):
                if prev.xy == cur.xy:
                    yield Diagnostic("W403", f"{what} repeats the vertex ({cur.x:g}, {cur.y:g})",
                                     cur.span, hint="remove the repeated point")
            problem = polygon_problem(shape.coords)
            if problem:
                code, msg = problem
                yield Diagnostic(code, f"{what} {msg}", shape.span)


def _finite(shape) -> bool:
    if isinstance(shape, PolygonShape):
        pts = shape.points
    elif isinstance(shape, BoxShape):
        pts = (shape.low, shape.high)
    elif isinstance(shape, DiscShape):
        pts = (shape.center,)
        if not math.isfinite(shape.radius.value):
            return False
    else:
        pts = (shape.point,)
    return all(math.isfinite(p.x) and math.isfinite(p.y) for p in pts)


def valid_shape(shape) -> bool:
    if not _finite(shape):
        return False
    if isinstance(shape, PolygonShape):
        return polygon_problem(shape.coords) is None
    if isinstance(shape, BoxShape):
        return shape.low.x != shape.high.x and shape.low.y != shape.high.y
    if isinstance(shape, DiscShape):
        return shape.radius.value > 0
    return True


def _outside_box(shape, box: BoxShape, box_polygon, tol: float) -> bool:
    """Whether the shape pokes out of the box by more than `tol` (area, or length for discs).

    Discs are tested exactly: the circumscribed polygon the solvers use for an obstacle pokes
    out of a box that the disc itself only touches."""
    if isinstance(shape, DiscShape):
        (x0, y0), _, (x1, y1), _ = box.corners
        cx, cy, r = shape.center.x, shape.center.y, shape.radius.value
        slack = RELATIVE_TOLERANCE * _scale(box.corners)
        return cx - r < x0 - slack or cx + r > x1 + slack or cy - r < y0 - slack or cy + r > y1 + slack
    return shape_geometry(shape, outer=True).difference(box_polygon).area > tol


@rule
class SceneGeometry(Rule):
    codes = ("E208", "E410", "E414")

    def check(self, plan: PlanFile):
        for s in plan.scenes:
            if s.bounds is None:
                yield Diagnostic("E208", f"scene '{s.name.text}' has no bounds", s.name.span,
                                 hint="add `bounds (xmin, ymin) (xmax, ymax)`: free space lies inside it")
                continue
            if not valid_shape(s.bounds):
                continue
            bounds = Polygon(s.bounds.corners)
            tol = RELATIVE_TOLERANCE * _scale(s.bounds.corners) ** 2
            usable = True
            for o in s.obstacles:
                if isinstance(o.shape, PointShape) or not valid_shape(o.shape):
                    usable = False  # reported by Sizes / Polygons
                    continue
                if _outside_box(o.shape, s.bounds, bounds, tol):
                    yield Diagnostic("E410", f"obstacle '{o.name.text}' is not inside the bounds "
                                             f"of scene '{s.name.text}'", o.span,
                                     hint="free space is the bounds box minus the obstacles; "
                                          "clip the obstacle to the box")
            if usable:
                free = scene_world(s).free_space
                if free.area <= tol:
                    yield Diagnostic("E414", f"scene '{s.name.text}' has no free space: the "
                                             "obstacles cover its bounds", s.name.span)


def _usable_scene(plan: PlanFile, name: str):
    s = plan.scene(name)
    if s is None or s.bounds is None or not valid_shape(s.bounds):
        return None
    if not all(valid_shape(o.shape) and not isinstance(o.shape, PointShape) for o in s.obstacles):
        return None
    return s


@rule
class TaskGeometry(Rule):
    codes = ("E411", "E412", "E413")

    def check(self, plan: PlanFile):
        for t in plan.tasks:
            if t.kind != "reach" or t.scene is None:
                continue
            scene = _usable_scene(plan, t.scene.text)
            if scene is None:
                continue
            world = scene_world(scene)
            free = world.free_space
            if free.is_empty:
                continue
            tol = world.tolerance
            obstacles = world.obstacle_union
            if t.start is not None and valid_shape(t.start):
                g = shape_geometry(t.start, outer=False)
                outside = g.difference(free.buffer(tol))
                inside_obstacle = g.intersection(obstacles).area > tol * world.size
                if (not outside.is_empty and (outside.area > tol * world.size or g.area == 0)) \
                        or inside_obstacle:
                    yield Diagnostic("E411", f"the start region of task '{t.name.text}' is not "
                                             "inside the free space"
                                     + (" (it overlaps an obstacle)" if inside_obstacle else ""),
                                     t.start.span, hint="the start region must lie in the bounds, "
                                                        "clear of every obstacle")
            boundary = free.boundary
            for g in t.goals:
                if isinstance(g, GoalEdge):
                    seg = LineString([g.a.xy, g.b.xy])
                    if seg.length <= tol:
                        yield Diagnostic("E412", "the goal edge has zero length", g.span)
                        continue
                    off = seg.difference(boundary.buffer(tol * 10))
                    if off.length > tol * 10:
                        yield Diagnostic("E412", "the goal edge does not lie on the boundary of "
                                                 f"the free space of scene '{scene.name.text}'",
                                         g.span, hint=_nearest_edge_hint(world, seg))
                elif isinstance(g, GoalRegion) and valid_shape(g.shape):
                    region = shape_geometry(g.shape, outer=False)
                    outside = region.difference(free.buffer(tol))
                    if not outside.is_empty and (outside.area > tol * world.size or region.area == 0):
                        yield Diagnostic("E413", "the goal region is not inside the free space of "
                                                 f"scene '{scene.name.text}'", g.span)


def _nearest_edge_hint(world, seg: LineString) -> str | None:
    best = min(world.edges, key=lambda e: e.segment().distance(seg), default=None)
    if best is None:
        return None
    owner = f"obstacle '{best.obstacle}'" if best.obstacle else "the bounds"
    return (f"the nearest boundary edge is ({best.a[0]:g}, {best.a[1]:g}) - "
            f"({best.b[0]:g}, {best.b[1]:g}) of {owner}")
