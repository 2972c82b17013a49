"""Sensorless orienting by pushing with a single fence (same search as squeezing).

Model: a straight fence pushes the part quasi-statically; the part turns until
the distance from its centre of mass to the fence (the radius function) reaches
a local minimum.  Conventions mirror :mod:`mplan.compiler.solvers.squeeze`:

* a push at world angle ``u``: the fence is the support line of the part with
  outward normal ``u`` (the fence sits on the ``+u`` side and moves towards
  ``-u``); ``u`` is a direction, so angles are reported in [0, 2 pi);
* ``alpha = u - x``; the radius function ``R(phi) = max_i (v_i - c) . e(phi)``
  about the centre ``c`` (declared pose) has period 2 pi; a push takes alpha to
  the local minimum of ``R`` reached by descent, ``x' = u - p(alpha)``;
* the centre defaults to the area centroid of the polygon as given (not of its
  hull); it must lie strictly inside the hull;
* like squeezing, planning works on a model of the part relative to the centre of its
  bounding box: a polygon that is k-fold symmetric within its tolerance (and has no
  declared centre) is planned as its exactly symmetric version.

``plan_push`` returns a :class:`~mplan.compiler.solvers.orient_search.SqueezePlan`
with ``kind == "push"``: ``steps`` are fence angles (first at 0),
``period_rad`` the period of the push function (2 pi unless the part is
rotationally symmetric about c, so an asymmetric part is oriented completely),
``margin_rad`` the tolerated fence-angle error (pi for a single push).
"""

from __future__ import annotations

import numpy as np

from mplan.runtime.squeeze_physics import REL_TOL, TWO_PI

from .orient_search import SqueezePlan, make_plan
from .part_model import (
    DegeneratePart,
    PartModel,
    as_points,
    check_size,
    part_size,
    relative_hull,
)
from .part_tolerance import (
    EXACT_SYMMETRY,
    centred,
    corners,
    cyclic_symmetry,
    exact_scale,
    part_tolerance,
    symmetrize,
)
from .support_function import Piecewise, SqueezeFunction, extrema, pieces

__all__ = ["RadiusFunction", "polygon_centroid", "push_model", "radius_function", "push_function",
           "plan_push"]


def polygon_centroid(vertices) -> np.ndarray:
    """Area centroid of the simple polygon with these vertices (in order)."""
    origin, rel = centred(as_points(vertices))  # relative: exact far from the origin
    scale = exact_scale(rel)  # exact rescaling: no overflow for huge parts
    p = rel / scale
    q = np.roll(p, -1, axis=0)
    cross = p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]
    area = 0.5 * float(cross.sum())
    size = part_size(p)
    if abs(area) <= REL_TOL * size * size:
        raise DegeneratePart("polygon has zero area: no centre of mass")
    cx = float(((p[:, 0] + q[:, 0]) * cross).sum()) / (6 * area)
    cy = float(((p[:, 1] + q[:, 1]) * cross).sum()) / (6 * area)
    return np.array([cx, cy]) * scale + origin



class RadiusFunction:
    """Exact radius function about ``center``, period 2 pi; extrema in [0, 2 pi)."""

    period = TWO_PI

    def __init__(self, hull: np.ndarray, center):
        self.hull = hull
        self.center = np.asarray(center, dtype=float)
        self.size = part_size(hull)
        breaks, w = pieces(hull, TWO_PI, center=self.center)
        self._f = Piecewise(breaks, w, TWO_PI, self.size)
        # pieces are concave where positive: the minimum is at a breakpoint
        ends = self._f.evaluate(breaks[:-1])
        if np.min(ends) <= self._f.tol:
            raise DegeneratePart("the centre of mass must lie strictly inside the part's hull")
        mins, maxs = extrema(self._f)
        self.minima = np.sort(np.mod(mins, TWO_PI))
        self.maxima = np.sort(np.mod(maxs, TWO_PI))

    def evaluate(self, phi) -> np.ndarray:
        return self._f.evaluate(phi)

    def push_function(self) -> SqueezeFunction:
        """The push function this radius function induces (full period 2 pi)."""
        return SqueezeFunction(self.minima, self.maxima, TWO_PI)


def _center(vertices, center):
    return polygon_centroid(vertices) if center is None else np.asarray(center, dtype=float)


def push_model(vertices, center):
    """(model, polygon as planned, centre): relative to the bounding box centre; the
    polygon symmetrized when it is symmetric within its tolerance and has no declared
    centre (a declared centre breaks the symmetry of the mass distribution)."""
    pts = as_points(vertices)
    tol = part_tolerance(pts)
    check_size(tol)
    origin, rel = centred(pts)
    polygon = rel
    sym_order, shift = 1, 0.0
    if center is None:
        ring = corners(rel)
        sym = cyclic_symmetry(ring, tol, origin) if len(ring) >= 3 else None
        if sym is not None and sym.order > 1:
            sym_order = sym.order
            if sym.residual > EXACT_SYMMETRY * tol.size:
                polygon = symmetrize(ring, sym)
                shift = sym.residual
    hull = relative_hull(polygon, tol)
    c = _center(polygon, None) if center is None else np.asarray(center, dtype=float) - origin
    if not np.all(np.isfinite(c)) or c.shape != (2,):
        raise ValueError(f"center must be a finite (x, y) point, got {center!r}")
    model = PartModel(origin, hull, tol, sym_order, polygon is not rel, shift)
    return model, polygon, c


def radius_function(vertices, center=None) -> RadiusFunction:
    model, _, c = push_model(vertices, center)
    return RadiusFunction(model.hull, c)


def push_function(vertices, center=None) -> SqueezeFunction:
    """The push function as a step function on [0, 2 pi) (see SqueezeFunction)."""
    return radius_function(vertices, center).push_function()


def plan_push(vertices, *, center=None, gripper_error_rad: float = 0.0,
              margin_floor_rad: float = 0.0) -> SqueezePlan:
    """Shortest push plan (unverified), same search, margin and floor rules as plan_squeeze."""
    model, polygon, c = push_model(vertices, center)
    sf = RadiusFunction(model.hull, c).push_function()
    given = tuple((float(x), float(y)) for x, y in as_points(vertices))
    part = model.absolute(polygon) if model.symmetrized else given
    return make_plan(model, sf, float(gripper_error_rad), "push", float(margin_floor_rad),
                     model_part=part)
