"""Exact strong backprojections SB(G, u) of compliant motion (LMT / Erdmann), via a ray arrangement
(exact up to floating-point snap rounding; see docs/preimage.md).

Every non-stuck motion under a command u with theta < 90 deg is monotone: free motion and sliding
on a non-sticking edge increase u.x at a rate bounded below, and sliding on an edge where both
tangential directions are possible implies that sticking is possible there. So a trajectory
either touches the goal or ends stuck at a *bad* point (a sticking edge point or sticking vertex
outside the goal); the free-space box has walls, so nothing escapes. Hence

    SB(G, u) = closed free space  minus  D,   D = weak backprojection of the bad set avoiding G.

D is uniform on every cell of the critical-ray arrangement for u (`arrangement.py`: faces, edge
pieces, vertices, and for a degenerate cone tracks and landings), so D is the set of cells from
which a bad cell is reachable in the arrangement's motion graph, goal cells being absorbing (a
reverse BFS); SB is assembled from the other cells. Forward projections use the same engine
(`forward.py`).
"""

from __future__ import annotations

from dataclasses import dataclass

import shapely
from shapely.geometry.base import BaseGeometry

from mplan.runtime.world import World

# MAX_RAY_ROUNDS, ArrangementTooLarge, build_arrangement and split_geometry are re-exported:
# callers outside the solvers import them from here.
from .arrangement import MAX_RAY_ROUNDS, ArrangementTooLarge, build_arrangement
from .geometry import EMPTY, assemble, split_geometry

__all__ = ["MAX_RAY_ROUNDS", "ArrangementTooLarge", "Backprojection", "build_arrangement",
           "split_geometry", "strong_backprojection"]


@dataclass(frozen=True)
class Backprojection:
    """SB(G, u) as exact polygons plus the lower-dimensional parts on the free-space boundary.

    `region`: union of the 2-D cells in SB (closed polygons, goal regions included);
    `boundary`: the wall segments in SB (goal edges included, and walls the robot is guaranteed
    to slide down into the goal), merged; `points`: free-space vertices in SB;
    `geometry`: the union of the three (what "x in SB" is tested against).
    """

    region: BaseGeometry
    boundary: BaseGeometry
    points: BaseGeometry
    geometry: BaseGeometry
    direction_rad: float
    info: dict

    @property
    def is_empty(self) -> bool:
        return self.geometry.is_empty

    def contains(self, geom: BaseGeometry, tol: float | None = None) -> bool:
        """Whether `geom` lies inside SB up to the tolerance `tol` (a buffer)."""
        if geom.is_empty:
            return True
        tol = 1e-7 if tol is None else tol
        return self.geometry.buffer(tol).covers(geom)


def strong_backprojection(world: World, goal: BaseGeometry, u: float) -> Backprojection:
    """Exact SB(goal, u): every trajectory under command u from these points touches the goal.

    `goal`: LineString/MultiLineString segments on the free-space boundary, Polygon/MultiPolygon
    regions in free space, or a GeometryCollection of both. See the module docstring.
    """
    arr = build_arrangement(world, u, mode="backward", goal=goal)
    dmask = arr.backward_closure(arr.bad, absorbing=arr.goal)
    good = ~dmask
    good[-1] = False  # the sink
    region, boundary, points = assemble(*arr.geometry_of(good))
    parts = [x for x in (region, boundary, points) if not x.is_empty]
    geometry = shapely.union_all(parts) if parts else EMPTY
    return Backprojection(region, boundary, points, geometry, u,
                          {**arr.info, "cells": arr.n_cells, "bad_cells": int(dmask.sum())})
