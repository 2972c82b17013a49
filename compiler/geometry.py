"""Model shapes -> shapely geometry, and the scene's `World` for the solvers.

Discs become regular polygons: circumscribed (`outer=True`, a superset, for start regions,
so a plan for the polygon covers the disc) or inscribed (`outer=False`, a subset, for goals,
so reaching the polygon reaches the disc).
"""

from __future__ import annotations

import math

from shapely.geometry import LineString, MultiLineString, Point, Polygon
from shapely.geometry.base import BaseGeometry
from shapely.ops import unary_union

from mplan.runtime.world import World

from .model import BoxShape, DiscShape, GoalEdge, GoalRegion, PointShape, PolygonShape, Scene, Task

DISC_SEGMENTS = 64


def snap_grid(world: World) -> float:
    """The planner's snap-rounding grid: the power of ten at or below the world's tolerance
    (1e-9 of the scene's size, or the float resolution of its coordinates if coarser)."""
    return 10.0 ** math.floor(math.log10(world.tolerance))


def containment_tolerance(world: World) -> float:
    """How far a set may poke out of another and still count as inside it, in the planner's
    and the verifier's exact checks: 1000 snap grids (the arrangement's snap rounding moves
    vertices by up to a grid, and sets are built from several such steps); 100 to 1000 times
    the world's tolerance."""
    return 1e3 * snap_grid(world)


def disc_polygon(cx: float, cy: float, r: float, *, outer: bool, n: int = DISC_SEGMENTS) -> Polygon:
    rr = r / math.cos(math.pi / n) if outer else r
    return Polygon([(cx + rr * math.cos(2 * math.pi * k / n), cy + rr * math.sin(2 * math.pi * k / n))
                    for k in range(n)])


def shape_geometry(shape, *, outer: bool) -> BaseGeometry:
    if isinstance(shape, PointShape):
        return Point(shape.point.xy)
    if isinstance(shape, BoxShape):
        return Polygon(shape.corners)
    if isinstance(shape, PolygonShape):
        return Polygon(shape.coords)
    if isinstance(shape, DiscShape):
        return disc_polygon(shape.center.x, shape.center.y, shape.radius.value, outer=outer)
    raise TypeError(f"not a shape: {shape!r}")


def scene_world(scene: Scene) -> World:
    x0, y0 = scene.bounds.corners[0]
    x1, y1 = scene.bounds.corners[2]
    return World(
        bounds=(x0, y0, x1, y1),
        obstacles=tuple((o.name.text, tuple(shape_geometry(o.shape, outer=True).exterior.coords)[:-1]
                         if not isinstance(o.shape, PointShape) else (o.shape.point.xy,))
                        for o in scene.obstacles),
        friction_coefficient=scene.mu,
        control_error=scene.theta,
        sensing_error=scene.epsilon,
    )


def start_geometry(task: Task) -> BaseGeometry:
    return shape_geometry(task.start, outer=True)


def goal_geometry(task: Task) -> BaseGeometry:
    """The union of the task's goal edges (segments) and goal regions (polygons)."""
    edges = [LineString([g.a.xy, g.b.xy]) for g in task.goals if isinstance(g, GoalEdge)]
    regions = [shape_geometry(g.shape, outer=False) for g in task.goals if isinstance(g, GoalRegion)]
    parts: list[BaseGeometry] = []
    if edges:
        parts.append(MultiLineString(edges) if len(edges) > 1 else edges[0])
    if regions:
        parts.append(unary_union(regions))
    return parts[0] if len(parts) == 1 else unary_union(parts)
