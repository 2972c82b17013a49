"""The part as the orienting planners see it: checked vertices, hull relative to its centre.

Shared by squeezing (:mod:`~mplan.compiler.solvers.squeeze`) and pushing
(:mod:`~mplan.compiler.solvers.push`).  Every hull is computed relative to the centre of the
part's bounding box, so a part far from the origin is as good as one at it, and a part that
is k-fold symmetric within the tolerance of :mod:`~mplan.compiler.solvers.part_tolerance` is
replaced by its exactly symmetric model (see docs/squeeze.md, "Tolerance").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mplan.runtime.squeeze_physics import REL_TOL
from mplan.runtime.squeeze_physics import convex_hull as physics_convex_hull

from ..errors import DegeneratePart
from .part_tolerance import (
    EXACT_SYMMETRY,
    PartTolerance,
    centred,
    cyclic_symmetry,
    exact_scale,
    part_tolerance,
    symmetrize,
)

__all__ = [
    "DegeneratePart",
    "as_points",
    "part_size",
    "check_size",
    "relative_hull",
    "convex_hull",
    "PartModel",
    "part_model",
]


def as_points(vertices) -> np.ndarray:
    """The vertices as an (n, 2) float array; raises DegeneratePart for anything else."""
    try:
        pts = np.asarray(vertices, dtype=float)
    except (TypeError, ValueError) as exc:
        raise DegeneratePart(f"part vertices must be (x, y) number pairs: {exc}") from exc
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise DegeneratePart(f"part vertices must be a list of (x, y) pairs, got shape {pts.shape}")
    if len(pts) < 3:
        raise DegeneratePart(f"a part needs at least 3 vertices, got {len(pts)}")
    if not np.isfinite(pts).all():
        raise DegeneratePart("part vertices must be finite numbers")
    return pts


def part_size(pts: np.ndarray) -> float:
    """The diagonal of the points' bounding box."""
    return float(np.hypot(*(pts.max(axis=0) - pts.min(axis=0))))


def check_size(tol: PartTolerance) -> None:
    """The part's size is one floating point can work with; raises DegeneratePart."""
    if tol.size == 0.0:
        raise DegeneratePart("part is degenerate: all vertices coincide")
    if not math.isfinite(tol.size):
        raise DegeneratePart("the part's coordinates span more than 9e307, too close to the "
                             "largest float (1.8e308) to compute with")
    if tol.size <= 64.0 * tol.float_quantum:
        raise DegeneratePart(
            f"part is degenerate: its size {tol.size:.3g} is within 64 float steps of "
            f"{tol.float_quantum:.3g}, the spacing of floats at its coordinates: move it "
            f"closer to the origin")


def relative_hull(rel: np.ndarray, tol: PartTolerance) -> np.ndarray:
    """CCW hull of points already relative to the part's centre; raises DegeneratePart."""
    check_size(tol)
    try:
        h = physics_convex_hull(rel)
    except ValueError:
        raise DegeneratePart("part is degenerate: its vertices are collinear (zero area)") from None
    s = exact_scale(h)  # areas in units of s**2: no overflow
    g = h / s
    area = 0.5 * float(np.sum(g[:, 0] * np.roll(g[:, 1], -1) - np.roll(g[:, 0], -1) * g[:, 1]))
    if area <= max(REL_TOL * tol.size, 64.0 * tol.float_quantum) * (tol.size / s) / s:
        area *= s * s
        raise DegeneratePart(f"part is degenerate: zero area (area {area:.3g} for size "
                             f"{tol.size:.3g}, coordinates known to {tol.float_quantum:.3g})")
    return h


def convex_hull(vertices) -> np.ndarray:
    """CCW convex hull of the part as given (O(n log n)); raises DegeneratePart.

    Computed relative to the centre of the bounding box, so a part far from the origin
    is as good as one at it."""
    pts = as_points(vertices)
    origin, rel = centred(pts)
    return relative_hull(rel, part_tolerance(pts)) + origin


@dataclass(frozen=True)
class PartModel:
    """The part as the planner sees it (see docs/squeeze.md, "Tolerance").

    ``hull``: CCW hull relative to ``origin``; exactly ``symmetry``-fold symmetric.
    ``symmetrized``: the part is symmetric only within ``tolerance`` and ``hull`` is its
    symmetric version (each vertex moved by at most ``shift``).
    """

    origin: np.ndarray
    hull: np.ndarray
    tolerance: PartTolerance
    symmetry: int
    symmetrized: bool
    shift: float

    def absolute(self, pts) -> tuple[tuple[float, float], ...]:
        return tuple((float(x), float(y)) for x, y in np.asarray(pts) + self.origin)


def part_model(vertices) -> PartModel:
    """Hull of the part relative to its centre, symmetrized when it is symmetric within its
    tolerance (the decision of :func:`part_tolerance.cyclic_symmetry`, also lint's)."""
    pts = as_points(vertices)
    tol = part_tolerance(pts)
    origin, rel = centred(pts)
    hull = relative_hull(rel, tol)
    sym = cyclic_symmetry(hull, tol, origin)
    if sym.order < 2 or sym.residual <= EXACT_SYMMETRY * tol.size:
        return PartModel(origin, hull, tol, sym.order, False, 0.0)
    ideal = symmetrize(hull, sym)
    shift = float(np.max(np.hypot(*(ideal - hull).T)))
    return PartModel(origin, physics_convex_hull(ideal), tol, sym.order, True, shift)
