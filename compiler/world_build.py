"""From the model to what the solvers work on: shapes as shapely geometry, a scene as the
runtime's `World`, and the tolerances planner and verifier share (`snap_grid`,
`containment_tolerance`).

Discs become regular polygons (`DiscShape.vertices`): circumscribed (`outer=True`, a superset,
for start regions, so a plan for the polygon covers the disc) or inscribed (`outer=False`, a
subset, for goals, so reaching the polygon reaches the disc).
"""

from __future__ import annotations

import math

from shapely.geometry import LineString, MultiLineString, Point, Polygon
from shapely.geometry.base import BaseGeometry
from shapely.ops import unary_union

from mplan.runtime.world import World

from .model import GoalEdge, GoalRegion, Scene, Task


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


def shape_geometry(shape, *, outer: bool) -> BaseGeometry:
    """The shape as shapely geometry: a Point, or the Polygon of its vertices (a disc's
    circumscribed polygon if `outer`, else its inscribed one)."""
    coords = shape.vertices(outer=outer)
    return Polygon(coords) if shape.has_area else Point(coords[0])


def _obstacle_ring(shape) -> tuple[tuple[float, float], ...]:
    """The obstacle's vertices as the World stores them (a point stays one point)."""
    if not shape.has_area:
        return shape.vertices()
    return tuple(shape_geometry(shape, outer=True).exterior.coords)[:-1]


def scene_world(scene: Scene) -> World:
    x0, y0 = scene.bounds.corners[0]
    x1, y1 = scene.bounds.corners[2]
    return World(
        bounds=(x0, y0, x1, y1),
        obstacles=tuple((o.name.text, _obstacle_ring(o.shape)) for o in scene.obstacles),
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
