"""Parts: present, convex or warned, symmetric or warned, centre of mass inside."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from shapely.geometry import Point, Polygon

from ..diagnostics import Diagnostic
from ..model import PlanFile
from . import Rule, rule
from .geometry import RELATIVE_TOLERANCE, polygon_problem


def rotational_symmetry(coords, rel_tol: float = 1e-6) -> int:
    """The order k >= 1 of the polygon's rotational symmetry about its area centroid.

    k is the largest number such that rotating the polygon by 2 pi / k maps its vertex set
    (collinear vertices dropped) onto itself, within a tolerance relative to its size.
    """
    poly = Polygon(coords)
    pts = np.asarray(_corners(list(poly.exterior.coords)[:-1]), dtype=float)
    n = len(pts)
    c = np.asarray(poly.centroid.coords[0])
    rel = pts - c
    size = float(np.max(np.hypot(rel[:, 0], rel[:, 1])))
    tol = rel_tol * size
    for k in range(n, 1, -1):
        if n % k:
            continue
        a = 2 * math.pi / k
        rot = rel @ np.array([[math.cos(a), math.sin(a)], [-math.sin(a), math.cos(a)]])
        d = np.hypot(rot[:, None, 0] - rel[None, :, 0], rot[:, None, 1] - rel[None, :, 1])
        if np.all(d.min(axis=1) <= tol):
            return k
    return 1


def _corners(pts):
    """Vertices with collinear ones removed."""
    out = []
    n = len(pts)
    for i in range(n):
        a, b, c = pts[i - 1], pts[i], pts[(i + 1) % n]
        cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])
        scale = math.dist(a, b) * math.dist(b, c)
        if abs(cross) > 1e-12 * max(scale, 1e-300):
            out.append(b)
    return out


@rule
class PartShape(Rule):
    codes = ("E209", "W500", "W501", "E502")

    def check(self, plan: PlanFile):
        for p in plan.parts:
            name = p.name.text
            if p.polygon is None:
                yield Diagnostic("E209", f"part '{name}' has no polygon", p.name.span,
                                 hint="add `polygon (x, y) (x, y) (x, y) ...`")
                continue
            if polygon_problem(p.polygon.coords):
                continue
            convex, k, center_inside = _part_facts(p.polygon.coords,
                                                   p.center.xy if p.center else None)
            if not convex:
                yield Diagnostic("W500", f"part '{name}' is not convex: the squeeze acts on its "
                                         "convex hull", p.polygon.span,
                                 hint="parallel jaws touch only the hull; a push acts on the true "
                                      "centre of mass")
            if k > 1:
                yield Diagnostic("W501", f"part '{name}' has {k}-fold rotational symmetry: its "
                                         f"orientation is only defined up to {360 / k:g} deg",
                                 p.polygon.span)
            if p.center is not None and not center_inside:
                yield Diagnostic("E502", f"the center ({p.center.x:g}, {p.center.y:g}) of "
                                         f"part '{name}' lies outside the part", p.center.span,
                                 hint="the centre of mass of a solid part lies inside it")


@lru_cache(maxsize=4096)
def _part_facts(coords, center) -> tuple[bool, int, bool]:
    """(convex, order of rotational symmetry, center inside) of a valid polygon."""
    poly = Polygon(coords)
    hull = poly.convex_hull
    size = math.sqrt(hull.area)
    convex = not (hull.area - poly.area > RELATIVE_TOLERANCE * 1e3 * hull.area)
    k = rotational_symmetry(coords)
    inside = center is None or poly.buffer(RELATIVE_TOLERANCE * size).covers(Point(center))
    return convex, k, inside
