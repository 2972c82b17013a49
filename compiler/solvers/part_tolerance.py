"""One geometric tolerance per part, and the symmetry decision made with it.

Lint's symmetry warning (W501) and the squeeze and push planners both decide here, so a part
that lint calls k-fold symmetric is planned as k-fold symmetric (see docs/squeeze.md,
"Tolerance").

The tolerance is a length: two positions of the part closer than it are the same point.  It
comes from the coordinates' precision and the part's size:

* ``quantum``: one unit of the finest decimal digit written in the part's coordinates that
  look rounded (the shortest decimal that gives back each float; trailing zeros do not
  count).  A coordinate with at least :data:`ROUNDED_DIGITS` significant digits
  (``8.660254``, ``0.309``) is taken as rounded to its last digit, so it is off by at most
  ``quantum / 2``; shorter ones (``10``, ``0.5``, ``2e-6``) and integers are exact.  With no
  rounded coordinate the quantum is 0.
* ``float_quantum``: the spacing of floats at the largest coordinate (a part far from the
  origin is known no better than that, whatever was written).
* ``length = max(2 sqrt(2) * max(quantum, float_quantum), REL_TOL * size)``.  An exactly
  symmetric part rounded to ``quantum`` has every rotated vertex within ``2 sqrt(2) quantum``
  of its image about the fitted centre (two rounded points: ``sqrt(2) quantum``; the fitted
  centre: at most as much again), so rounding never hides a symmetry.

All work is relative to the part: coordinates are translated to the centre of their bounding
box first (exact for a part far from the origin, by Sterbenz's lemma).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mplan.runtime.squeeze_physics import REL_TOL

__all__ = [
    "REL_TOL",
    "PartTolerance",
    "decimals",
    "written_quantum",
    "part_tolerance",
    "centred",
    "Symmetry",
    "corners",
    "cyclic_symmetry",
    "rotational_symmetry",
    "symmetrize",
]

#: Rounded copies of an exactly symmetric part match within this many quanta (see above).
SYMMETRY_QUANTA = 2.0 * math.sqrt(2.0)


@dataclass(frozen=True)
class PartTolerance:
    quantum: float  # unit of the finest written decimal digit; 0 for integer coordinates
    float_quantum: float  # spacing of floats at the largest coordinate
    size: float  # diagonal of the bounding box
    length: float  # positions closer than this are the same point

    def describe(self) -> str:
        q = max(self.quantum, self.float_quantum)
        return f"{self.length:.3g} (coordinates known to {q:.3g}, part size {self.size:.3g})"


#: A coordinate with at least this many significant digits is taken as rounded.
ROUNDED_DIGITS = 3


def decimals(value: float) -> tuple[int, int]:
    """(digits after the point, significant digits) of the shortest text of ``value``."""
    text = repr(abs(float(value))).lower()
    mantissa, _, exponent = text.partition("e")
    whole, _, fraction = mantissa.partition(".")
    fraction = fraction.rstrip("0")
    significant = len((whole + fraction).lstrip("0").rstrip("0"))
    return max(0, len(fraction) - (int(exponent) if exponent else 0)), significant


def written_quantum(values) -> float:
    """Unit of the finest digit among the coordinates that look rounded (0 if none)."""
    finest = 0
    for v in values:
        d, significant = decimals(v)
        if significant >= ROUNDED_DIGITS:
            finest = max(finest, d)
    return 10.0 ** -finest if finest > 0 else 0.0


def part_tolerance(points) -> PartTolerance:
    """The tolerance of a part given by its (finite) vertex coordinates."""
    p = np.asarray(points, dtype=float)
    quantum = written_quantum(p.ravel().tolist())
    magnitude = float(np.max(np.abs(p))) if p.size else 0.0
    float_quantum = float(np.spacing(magnitude))
    size = float(np.hypot(*(p.max(axis=0) - p.min(axis=0))))
    length = max(SYMMETRY_QUANTA * max(quantum, float_quantum), REL_TOL * size)
    return PartTolerance(quantum, float_quantum, size, length)


def centred(points) -> tuple[np.ndarray, np.ndarray]:
    """(origin, points - origin) with the origin at the centre of the bounding box."""
    p = np.asarray(points, dtype=float)
    origin = 0.5 * (p.min(axis=0) + p.max(axis=0))
    return origin, p - origin


def corners(points) -> np.ndarray:
    """The polygon's vertices without repeated and (to float precision) collinear ones."""
    p = np.asarray(points, dtype=float)
    p = p[np.any(p != np.roll(p, 1, axis=0), axis=1)]
    if len(p) < 3:
        return p
    a, c = np.roll(p, 1, axis=0), np.roll(p, -1, axis=0)
    u, v = p - a, c - p
    cross = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    scale = np.hypot(*u.T) * np.hypot(*v.T)
    return p[np.abs(cross) > 1e-12 * np.maximum(scale, 1e-300)]


def rotational_symmetry(points) -> Symmetry:
    """The symmetry of a polygon (collinear vertices dropped) within its part tolerance:
    the one decision lint and the planners share."""
    origin, rel = centred(points)
    sym = cyclic_symmetry(corners(rel), part_tolerance(points).length)
    return Symmetry(sym.order, sym.centre + origin, sym.residual)


def _rotation(a: float) -> np.ndarray:
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


def _divisors_descending(n: int) -> list[int]:
    small = [k for k in range(1, math.isqrt(n) + 1) if n % k == 0]
    return sorted({*small, *(n // k for k in small)}, reverse=True)


@dataclass(frozen=True)
class Symmetry:
    order: int  # k: the polygon is k-fold rotationally symmetric
    centre: np.ndarray  # fixed point of the rotation
    residual: float  # largest distance of a turned vertex from its image


def _turn(p: np.ndarray) -> float:
    """+1 for a counter-clockwise vertex order, -1 for clockwise."""
    q = p - p.mean(axis=0)
    area2 = float(np.sum(q[:, 0] * np.roll(q[:, 1], -1) - np.roll(q[:, 0], -1) * q[:, 1]))
    return 1.0 if area2 >= 0 else -1.0


def cyclic_symmetry(points, tol: float) -> Symmetry:
    """The largest k such that turning the polygon by 2 pi / k about some centre maps every
    vertex to the vertex n / k places on, within ``tol``.

    A rotation keeps the cyclic order of a polygon's vertices, so only the shift ``n / k``
    needs testing: O(n) per divisor k of n.  The centre is the least-squares one for that
    correspondence (for ``b_i = R p_i - p_{i+s}`` the residuals are ``b_i - mean(b)``).
    """
    p = np.asarray(points, dtype=float)
    n = len(p)
    turn = _turn(p)
    for k in _divisors_descending(n):
        if k < 2:
            break
        rot = _rotation(turn * 2.0 * math.pi / k)
        b = p @ rot.T - np.roll(p, -(n // k), axis=0)
        bm = b.mean(axis=0)
        residual = float(np.max(np.hypot(*(b - bm).T)))
        if residual <= tol:
            # R (p_i - c) + c = p_{i+s}  =>  b_i = (R - I) c for the fixed point c
            centre = np.linalg.solve(rot - np.eye(2), bm)
            return Symmetry(k, centre, residual)
    return Symmetry(1, p.mean(axis=0), 0.0)


def symmetrize(points, sym: Symmetry) -> np.ndarray:
    """The exactly k-fold symmetric polygon nearest to ``points`` (same cyclic order): each
    vertex is replaced by the mean of its orbit, turned back into place."""
    pts = np.asarray(points, dtype=float)
    k, n = sym.order, len(pts)
    if k < 2 or n % k:
        return pts.copy()
    p = pts - sym.centre
    s = n // k
    orbits = p.reshape(k, s, 2)  # orbits[j, i] = vertex i + j s
    angles = _turn(pts) * 2.0 * math.pi * np.arange(k) / k
    c, sn = np.cos(angles)[:, None], np.sin(angles)[:, None]
    # turn vertex i + j s back by j * 2 pi / k onto vertex i, then average
    back_x = c * orbits[..., 0] + sn * orbits[..., 1]
    back_y = -sn * orbits[..., 0] + c * orbits[..., 1]
    mx, my = back_x.mean(axis=0), back_y.mean(axis=0)
    out = np.empty_like(orbits)
    out[..., 0] = c * mx[None, :] - sn * my[None, :]
    out[..., 1] = sn * mx[None, :] + c * my[None, :]
    return out.reshape(n, 2) + sym.centre
