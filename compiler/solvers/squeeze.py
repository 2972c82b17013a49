"""Sensorless orienting of convex parts by squeezing (Goldberg 1993).

Conventions (see docs/squeeze.md):

* part orientation ``x``: CCW rotation of the part from its declared pose (rad);
* squeeze angle ``u``: direction along which the jaws close, CCW from world +x;
  ``u`` and ``u + pi`` are the same squeeze, angles are reported in [0, pi);
* ``alpha = u - x``; a squeeze takes ``alpha`` to ``s(alpha)``, the local minimum
  of the width function ``D`` reached by descent, and the part ends at
  ``x' = u - s(alpha)``;
* the first squeeze of every plan is at 0, later ones are world-frame angles.

The planner works on a *model* of the part (:func:`part_model`): its hull relative to the
centre of its bounding box, made exactly k-fold symmetric when the part is k-fold symmetric
within the tolerance of :mod:`~mplan.compiler.solvers.part_tolerance` (the coordinates'
precision), so that rounding of the written coordinates never becomes a feature a plan
exploits.  Inside the model, decisions use :data:`REL_TOL`, relative to the size of the part:
lengths below ``REL_TOL * size`` and angles below ``REL_TOL`` radians count as zero.  A plan
whose margin is below a physical floor (``margin_floor_rad``) is not returned.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from mplan.runtime.squeeze_physics import REL_TOL as PHYSICS_REL_TOL
from mplan.runtime.squeeze_physics import TWO_PI
from mplan.runtime.squeeze_physics import convex_hull as physics_convex_hull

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
    "REL_TOL",
    "DegeneratePart",
    "NoPlan",
    "MarginBelowFloor",
    "DEFAULT_MARGIN_FLOOR_RAD",
    "PartModel",
    "part_model",
    "SqueezeStep",
    "SqueezePlan",
    "WidthFunction",
    "SqueezeFunction",
    "convex_hull",
    "width_function",
    "squeeze_function",
    "plan_squeeze",
]

#: The single tolerance of the solver, relative to the part's size.
REL_TOL = PHYSICS_REL_TOL  # one tolerance for planner and physics

_BISECT_ITERS = 44  # interval halvings: T/4 * 2**-44 < 1e-13 rad
#: The smallest robustness margin a plan may have unless the task states its gripper error:
#: no gripper, part or camera distinguishes orientations closer than a hundredth of a degree.
DEFAULT_MARGIN_FLOOR_RAD = math.radians(0.01)


class DegeneratePart(ValueError):
    """The part has fewer than three non-collinear vertices or zero area."""


class NoPlan(Exception):
    """No plan satisfies the request; the message says why (e.g. the best margin)."""

    def __init__(self, message: str, best_margin_rad: float | None = None,
                 best_steps: int | None = None):
        super().__init__(message)
        self.best_margin_rad, self.best_steps = best_margin_rad, best_steps


class MarginBelowFloor(NoPlan):
    """Every plan's margin is below the physical floor: it would exploit rounding."""

    def __init__(self, message: str, best_margin_rad: float, best_steps: int, floor_rad: float):
        super().__init__(message, best_margin_rad, best_steps)
        self.floor_rad = floor_rad


@dataclass(frozen=True)
class SqueezeStep:
    angle_rad: float

    @property
    def angle_deg(self) -> float:
        return math.degrees(self.angle_rad)


@dataclass(frozen=True)
class SqueezePlan:
    """A sensorless orienting plan.

    ``steps``: world-frame action angles, the first at 0.  For squeezes they are in
    [0, pi); for pushes (``kind == "push"``) they are fence directions in [0, 2 pi).
    ``period_rad``: period ``T`` of the squeeze (push) function; the final
    orientation is known modulo ``T``.  ``final_orientations_rad``: every final
    orientation the world can see, sorted in [0, 2 pi).  ``margin_rad``: the
    largest error ``e`` such that the plan works whenever every action is off by
    anything in (-e, e) (see docs/squeeze.md); a one-action plan tolerates any
    error and reports half the action period (pi/2 for squeezes, pi for pushes).
    """

    steps: tuple[SqueezeStep, ...]
    period_rad: float
    final_orientations_rad: tuple[float, ...]
    margin_rad: float
    hull: tuple[tuple[float, float], ...]
    verification: dict = field(default_factory=dict, compare=False)
    kind: str = "squeeze"
    #: the part the plan is for (what the runtime simulates): the part as given, or its
    #: symmetric model when the part is symmetric only within its precision
    model_part: tuple[tuple[float, float], ...] = ()
    symmetry: int = 1  # rotational symmetry order of the model

    @property
    def angles_deg(self) -> tuple[float, ...]:
        return tuple(math.degrees(s.angle_rad) for s in self.steps)


# --------------------------------------------------------------------------- hull


def _as_points(vertices) -> np.ndarray:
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


def _size(pts: np.ndarray) -> float:
    return float(np.hypot(*(pts.max(axis=0) - pts.min(axis=0))))


def _check_size(tol: PartTolerance) -> None:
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


def _relative_hull(rel: np.ndarray, tol: PartTolerance) -> np.ndarray:
    """CCW hull of points already relative to the part's centre; raises DegeneratePart."""
    _check_size(tol)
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
    pts = _as_points(vertices)
    origin, rel = centred(pts)
    return _relative_hull(rel, part_tolerance(pts)) + origin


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
    pts = _as_points(vertices)
    tol = part_tolerance(pts)
    origin, rel = centred(pts)
    hull = _relative_hull(rel, tol)
    sym = cyclic_symmetry(hull, tol, origin)
    if sym.order < 2 or sym.residual <= EXACT_SYMMETRY * tol.size:
        return PartModel(origin, hull, tol, sym.order, False, 0.0)
    ideal = symmetrize(hull, sym)
    shift = float(np.max(np.hypot(*(ideal - hull).T)))
    return PartModel(origin, physics_convex_hull(ideal), tol, sym.order, True, shift)


# ------------------------------------------------------ piecewise sinusoid functions


class _Piecewise:
    """f(phi) = w_j . e(phi) on [B_j, B_{j+1}), B lifted over one period starting at B_0."""

    def __init__(self, breaks: np.ndarray, w: np.ndarray, period: float, size: float):
        self.breaks = breaks  # length N+1, breaks[N] = breaks[0] + period
        self.w = w  # (N, 2)
        self.period = period
        self.size = size
        self.tol = REL_TOL * size

    def _lift(self, phi):
        b0 = self.breaks[0]
        r = np.mod(np.asarray(phi, dtype=float) - b0, self.period) + b0
        j = np.clip(np.searchsorted(self.breaks, r, side="right") - 1, 0, len(self.w) - 1)
        return r, j

    def evaluate(self, phi) -> np.ndarray:
        r, j = self._lift(phi)
        w = self.w[j]
        return w[..., 0] * np.cos(r) + w[..., 1] * np.sin(r)

    def derivative(self, phi) -> np.ndarray:
        r, j = self._lift(phi)
        w = self.w[j]
        return -w[..., 0] * np.sin(r) + w[..., 1] * np.cos(r)


def _normals(h: np.ndarray) -> np.ndarray:
    e = np.roll(h, -1, axis=0) - h
    return np.arctan2(e[:, 1], e[:, 0]) - 0.5 * math.pi  # outward normal of edge k


def _support_table(h: np.ndarray):
    """Support vertex lookup: vertex k is extreme for directions in [theta_{k-1}, theta_k]."""
    th = np.mod(_normals(h), TWO_PI)
    order = np.argsort(th, kind="stable")
    sorted_th = th[order]
    n = len(h)

    def support(phi):
        i = np.searchsorted(sorted_th, np.mod(phi, TWO_PI), side="left") % n
        return order[i]

    return support


def _pieces(h: np.ndarray, period: float, center=None):
    """Breakpoints and contact vectors of the width (center None) or radius function.

    The breakpoints are the edge normals (mod the period), i.e. the events of the
    rotating calipers; the contact pair on every piece is an antipodal pair
    (width) or the support vertex (radius).
    """
    b = np.unique(np.mod(_normals(h), period))
    breaks = np.append(b, b[0] + period)
    mids = 0.5 * (breaks[:-1] + breaks[1:])
    support = _support_table(h)
    top = h[support(mids)]
    if center is None:
        w = top - h[support(mids + math.pi)]
    else:
        w = top - np.asarray(center, dtype=float)
    return breaks, w


def _extrema(f: _Piecewise):
    """Strict local minima and maxima of a piecewise sinusoid, alternating, lifted.

    Every piece is concave (f > 0), so its derivative decreases; at a breakpoint the
    derivative jumps up.  Derivative signs at the piece ends are classified with
    the size-relative tolerance; a minimum is a - to + change of sign (at a
    breakpoint), a maximum a + to - change (a smooth peak inside a piece).  A zero
    derivative next to a breakpoint is an inflection (e.g. the legs of a right
    triangle), not an extremum.
    """
    breaks, w, tol = f.breaks, f.w, f.tol
    n = len(w)
    a, b = breaks[:-1], breaks[1:]
    dl = -w[:, 0] * np.sin(a) + w[:, 1] * np.cos(a)
    dr = -w[:, 0] * np.sin(b) + w[:, 1] * np.cos(b)
    seq = np.empty(2 * n, dtype=int)
    seq[0::2] = np.sign(dl) * (np.abs(dl) > tol)
    seq[1::2] = np.sign(dr) * (np.abs(dr) > tol)
    nz = np.flatnonzero(seq)
    if nz.size == 0:
        raise DegeneratePart("support function is constant: no stable orientation")
    s = seq[nz]
    trans = np.flatnonzero(s != np.roll(s, -1))
    if trans.size < 2:
        raise DegeneratePart("support function has no strict extrema")
    period = f.period
    nxt = np.roll(nz, -1)
    mins: list[float] = []
    maxs: list[float] = []
    for t in trans:
        p, q = int(nz[t]), int(nxt[t])
        if q <= p:
            q += 2 * n
        if s[t] < 0:  # minimum at one of the breakpoints crossed between entries p and q
            ks = [(e + 1) // 2 for e in range(p, q) if e % 2 == 1]
            if not ks:
                ks = [(q + 1) // 2]
            ang = np.array([breaks[k % n] + period * (k // n) for k in ks])
            vals = f.evaluate(ang)
            mins.append(float(ang[int(np.argmin(vals))]))
        else:  # maximum inside one of the pieces spanned
            best, best_val = None, -math.inf
            for jj in range(p // 2, q // 2 + 1):
                j, lap = jj % n, period * (jj // n)
                lo, hi = breaks[j], breaks[j + 1]
                pw = math.atan2(w[j, 1], w[j, 0])
                pw += TWO_PI * round((0.5 * (lo + hi) - pw) / TWO_PI)
                pw = min(max(pw, lo), hi)
                val = w[j, 0] * math.cos(pw) + w[j, 1] * math.sin(pw)
                if val > best_val:
                    best, best_val = pw + lap, val
            maxs.append(float(best))
    b0 = breaks[0]
    mins_a = np.sort(np.mod(np.array(mins) - b0, period) + b0)
    maxs_a = np.sort(np.mod(np.array(maxs) - b0, period) + b0)
    return mins_a, maxs_a


class WidthFunction:
    """Exact width (diameter) function ``D(phi)`` of a convex part, period pi.

    ``D(phi) = |w_j . (cos phi, sin phi)|`` on each piece, ``w_j`` the vertex
    difference of the antipodal pair.  ``minima``/``maxima``: strict local extrema
    in [0, 2 pi) (each appears twice, phi and phi + pi).
    """

    def __init__(self, hull: np.ndarray):
        self.hull = hull
        self.size = _size(hull)
        breaks, w = _pieces(hull, math.pi)
        self._f = _Piecewise(breaks, w, math.pi, self.size)
        mins, maxs = _extrema(self._f)
        self._minima_pi = np.sort(np.mod(mins, math.pi))
        self._maxima_pi = np.sort(np.mod(maxs, math.pi))
        self.minima = np.concatenate([self._minima_pi, self._minima_pi + math.pi])
        self.maxima = np.concatenate([self._maxima_pi, self._maxima_pi + math.pi])
        self.breakpoints = np.mod(breaks[:-1], math.pi)

    period = math.pi

    def evaluate(self, phi) -> np.ndarray:
        return self._f.evaluate(phi)

    def derivative(self, phi) -> np.ndarray:
        return self._f.derivative(phi)


class SqueezeFunction:
    """The squeeze (or push) function: a monotone step function of alpha.

    ``breakpoints``: the maxima ``m_0 < ... < m_{K-1}`` in [0, P) (``P`` = pi for
    squeezing, 2 pi for pushing).  ``values``: ``v_i``, the minimum reached from
    the basin ``[m_i, m_{i+1})`` (``m_K = m_0 + P``), lifted so that
    ``m_i < v_i < m_{i+1}``.  ``s(alpha + P) = s(alpha) + P``.  Convention for the
    unstable, measure-zero case: a part exactly at a maximum ``m_i`` goes to
    ``v_i``, i.e. towards increasing alpha (basins are closed on the left).
    ``period``: the smallest ``T = P / k`` with ``s(alpha + T) = s(alpha) + T``.
    """

    def __init__(self, minima, maxima, full_period: float):
        p = full_period
        m = np.sort(np.mod(np.asarray(maxima, dtype=float), p))
        v = np.mod(np.asarray(minima, dtype=float), p)
        idx = np.searchsorted(m, v, side="right") - 1
        v = np.where(idx < 0, v + p, v)
        idx = np.where(idx < 0, len(m) - 1, idx)
        order = np.argsort(idx, kind="stable")
        if len(m) != len(v) or not np.array_equal(idx[order], np.arange(len(m))):
            raise RuntimeError("internal error: minima and maxima do not alternate")
        self.breakpoints = m
        self.values = v[order]
        self.full_period = p
        self.period, self.symmetry = _detect_period(self.breakpoints, self.values, p)

    @property
    def stable_orientations(self) -> np.ndarray:
        """Step values modulo the full period, sorted."""
        return np.sort(np.mod(self.values, self.full_period))

    def apply(self, alpha) -> np.ndarray:
        a = np.asarray(alpha, dtype=float)
        m, p = self.breakpoints, self.full_period
        q = np.floor((a - m[0]) / p)
        r = a - q * p
        i = np.clip(np.searchsorted(m, r, side="right") - 1, 0, len(m) - 1)
        return self.values[i] + q * p


def _detect_period(m: np.ndarray, v: np.ndarray, p: float):
    """Smallest T = p/k with the step function invariant under a shift by T."""
    k_all = len(m)
    mm = np.concatenate([m, m + p])
    vv = np.concatenate([v, v + p])
    for k in range(k_all, 1, -1):
        if k_all % k:
            continue
        s, t = k_all // k, p / k
        if (
            np.max(np.abs(mm[s : s + k_all] - m - t)) <= REL_TOL
            and np.max(np.abs(vv[s : s + k_all] - v - t)) <= REL_TOL
        ):
            return t, k
    return p, 1


def width_function(vertices) -> WidthFunction:
    """The width function of the part's model (see :func:`part_model`)."""
    return WidthFunction(part_model(vertices).hull)


def squeeze_function(vertices) -> SqueezeFunction:
    wf = width_function(vertices)
    return SqueezeFunction(wf._minima_pi, wf._maxima_pi, math.pi)


# ------------------------------------------------------------------ backward search


class _Core:
    """Step function reduced to one period T, lifted over two periods."""

    def __init__(self, sf: SqueezeFunction):
        kp = len(sf.breakpoints) // sf.symmetry
        t = sf.period
        m, v = sf.breakpoints[:kp], sf.values[:kp]
        self.T = t
        self.kp = kp
        self.M = np.concatenate([m, m + t, m + 2 * t, [m[0] + 3 * t]])
        self.V = np.concatenate([v, v + t, v + 2 * t])
        gaps = np.diff(np.append(v, v[0] + t))
        g = int(np.argmax(gaps))
        self.start = (g + 1) % kp  # first stable value after the largest gap
        self.sigma0 = t - float(gaps[g])  # span of all stable values modulo T


def _search(core: _Core, e: float):
    """Goldberg's greedy backward search; intervals (a, b) in backward order, or None.

    Interval (a, b) is the set of relative angles [M_a, M_{b+1}) (closed left,
    open right), whose image is {V_a, ..., V_b}.  A finite set of orientations of
    span sigma can be put inside it by one squeeze, robustly against errors up to
    e in every squeeze, iff sigma + 4 e < |[M_a, M_{b+1})| (strict, with REL_TOL).
    """
    kp, M, V = core.kp, core.M, core.V
    if kp == 1:
        return []
    idx = np.arange(kp)
    widths = M[1 : kp + 1] - M[:kp]
    b = int(np.argmax(widths))
    intervals = [(b, b)]
    width = float(widths[b])
    for _ in range(4 * kp + 8):
        if core.sigma0 + 4 * e < width - REL_TOL:
            return intervals
        lim = V[:kp] + (width - 4 * e - REL_TOL)
        j = np.searchsorted(V, lim, side="left") - 1
        cand = np.where(j >= idx, M[np.maximum(j, 0) + 1] - M[idx], -np.inf)
        i = int(np.argmax(cand))
        new = float(cand[i])
        if not new > width + REL_TOL:
            return None  # no progress: no plan for this error
        intervals.append((i, int(j[i])))
        width = new
    return None


def _recover(core: _Core, intervals):
    """World-frame actions (first at 0), each in the middle of its valid range."""
    M, V = core.M, core.V
    us = [0.0]
    slacks = []
    pa, pb = core.start, core.start + core.kp - 1
    for a, b in reversed(intervals):
        lo = M[a] - V[pa]
        hi = M[b + 1] - V[pb]
        slack = float(hi - lo)
        slacks.append(slack)
        us.append(us[-1] + float(lo) + 0.5 * slack)
        pa, pb = a, b
    final = us[-1] - float(V[pa])
    return us, final, slacks


def _works(core: _Core, us, e: float) -> bool:
    """Exact interval propagation with every action off by anything in [-e, e].

    The state is the set of possible stable values (indices modulo T); each
    value's orientation is known up to the error of the action that produced it,
    so the relative angle seen by the next action is known up to 2 e.
    """
    M, V, t, kp = core.M, core.V, core.T, core.kp
    cur = np.arange(kp)  # after the first action every stable value is possible
    for prev_u, u in zip(us[:-1], us[1:], strict=True):
        centers = (u - prev_u) + V[cur]
        lo, hi = centers - 2 * e, centers + 2 * e
        q = np.floor((lo - M[0]) / t)
        lo, hi = lo - q * t, hi - q * t
        i_lo = np.searchsorted(M, lo, side="right") - 1
        i_hi = np.searchsorted(M, hi, side="right") - 1
        if np.any(i_hi - i_lo >= kp):
            return False
        cover = np.zeros(len(M) + 1, dtype=np.int64)
        np.add.at(cover, i_lo, 1)
        np.add.at(cover, i_hi + 1, -1)
        hit = np.flatnonzero(np.cumsum(cover) > 0)
        cur = np.unique(hit % kp)
    return len(cur) == 1


def _exact_margin(core: _Core, us, slacks, action_period: float) -> float:
    """Supremum of the errors the plan tolerates (exact interval propagation).

    ``min(slack) / 4`` always works (two consecutive actions can be off by 2 e
    relative to each other); usually it is also the supremum, which one
    propagation just above it confirms; otherwise bisection finds the supremum.
    """
    if len(us) == 1:
        return 0.5 * action_period
    if not _works(core, us, 0.0):
        raise RuntimeError("internal error: recovered plan does not work without errors")
    base = 0.25 * min(slacks)
    if not _works(core, us, base * (1 + 1e-9) + 1e-15):
        return base
    lo, hi = base, 0.5 * core.T
    for _ in range(_BISECT_ITERS):
        mid = 0.5 * (lo + hi)
        if _works(core, us, mid):
            lo = mid
        else:
            hi = mid
    return lo


def _best_plan(core: _Core, e_req: float, action_period: float, what: str):
    """Shortest plan with margin >= e_req; among those the largest margin."""
    if not (e_req >= 0.0 and math.isfinite(e_req)):
        raise ValueError(f"gripper error must be a finite non-negative angle, got {e_req!r}")
    intervals = _search(core, e_req)
    if intervals is None:
        # the largest error any plan (of any length) of this kind tolerates
        lo, hi = 0.0, e_req
        if _search(core, 0.0) is None:  # pragma: no cover - Goldberg: always solvable
            raise NoPlan(f"no {what} plan exists for this part")
        for _ in range(_BISECT_ITERS):
            mid = 0.5 * (lo + hi)
            if _search(core, mid) is not None:
                lo = mid
            else:
                hi = mid
        best = _search(core, lo)
        us, final, slacks = _recover(core, best)
        margin = _exact_margin(core, us, slacks, action_period)
        if margin >= e_req:
            return us, final, margin
        raise NoPlan(
            f"no {what} plan tolerates a gripper error of {math.degrees(e_req):.6g} deg; "
            f"best margin found {math.degrees(margin):.6g} deg ({margin:.6g} rad) "
            f"with {len(us)} {what}s",
            margin, len(us),
        )
    k0 = len(intervals)
    if k0 > 0:  # maximise the margin among plans of the shortest length
        lo, hi = e_req, 0.25 * core.T
        for _ in range(_BISECT_ITERS):
            mid = 0.5 * (lo + hi)
            r = _search(core, mid)
            if r is not None and len(r) <= k0:
                lo = mid
            else:
                hi = mid
        intervals = _search(core, lo)
    us, final, slacks = _recover(core, intervals)
    margin = _exact_margin(core, us, slacks, action_period)
    return us, final, margin


def _orbit(x: float, t: float) -> tuple[float, ...]:
    k = int(round(TWO_PI / t))
    vals = np.mod(x + t * np.arange(k), TWO_PI)
    vals = np.where(vals >= TWO_PI - 1e-15, 0.0, vals)
    return tuple(float(a) for a in np.sort(vals))


def _robust_plan(core: _Core, e_req: float, floor: float, action_period: float, what: str):
    """``_best_plan`` for ``e_req``; if its margin is below ``floor``, the search again with
    ``floor`` as the required margin (a longer plan may have a larger margin)."""
    us, final, margin = _best_plan(core, e_req, action_period, what)
    if margin >= floor:
        return us, final, margin
    try:
        return _best_plan(core, floor, action_period, what)
    except NoPlan as e:
        best = max(margin, e.best_margin_rad or 0.0)
        steps = len(us) if best == margin else e.best_steps
        raise MarginBelowFloor(
            f"the best {what} plan ({steps} {what}s) has a margin of {math.degrees(best):.3g} "
            f"deg, below the physical floor of {math.degrees(floor):.3g} deg: it relies on "
            f"orientations that differ by less than any gripper can tell apart",
            best, steps, floor,
        ) from None


def _make_plan(model: PartModel, sf: SqueezeFunction, e_req: float, kind: str,
               floor: float = 0.0, model_part=None) -> SqueezePlan:
    core = _Core(sf)
    action_period = math.pi if kind == "squeeze" else TWO_PI
    if not (floor >= 0.0 and math.isfinite(floor)):
        raise ValueError(f"margin floor must be a finite non-negative angle, got {floor!r}")
    us, final, margin = _robust_plan(core, e_req, floor, action_period, kind)
    steps = []
    for u in us:
        a = math.fmod(u, action_period)
        if a < 0:
            a += action_period
        if a >= action_period - 1e-15:
            a = 0.0
        steps.append(SqueezeStep(a))
    return SqueezePlan(
        steps=tuple(steps),
        period_rad=float(sf.period),
        final_orientations_rad=_orbit(final, sf.period),
        margin_rad=float(margin),
        hull=model.absolute(model.hull),
        verification={},
        kind=kind,
        model_part=model.absolute(model.hull) if model_part is None else model_part,
        symmetry=model.symmetry,
    )


def plan_squeeze(vertices, *, gripper_error_rad: float = 0.0,
                 margin_floor_rad: float = 0.0) -> SqueezePlan:
    """Shortest squeeze plan orienting the part up to its period T (unverified).

    Among the shortest plans with margin >= ``gripper_error_rad`` the one with the
    largest margin is returned; if its margin is below ``margin_floor_rad`` the shortest
    plan with at least that margin.  Raises :class:`NoPlan` if no plan reaches the
    requested margin (the message states the best margin found),
    :class:`MarginBelowFloor` if none reaches the floor, and :class:`DegeneratePart` for
    degenerate parts.  The plan is made for :func:`part_model` of the part; its
    ``model_part`` is the part as given unless the model was symmetrized.
    """
    model = part_model(vertices)
    wf = WidthFunction(model.hull)
    sf = SqueezeFunction(wf._minima_pi, wf._maxima_pi, math.pi)
    given = tuple((float(x), float(y)) for x, y in _as_points(vertices))
    return _make_plan(model, sf, float(gripper_error_rad), "squeeze", float(margin_floor_rad),
                      model_part=None if model.symmetrized else given)
