"""Support-function machinery shared by squeezing and pushing.

The width function of a convex part (squeezing) and its radius function about a centre
(pushing) are both *piecewise sinusoids*: ``f(phi) = w_j . (cos phi, sin phi)`` on the pieces
between the edge normals (the events of the rotating calipers), with ``w_j`` the vertex
difference of the antipodal pair (width) or the support vertex minus the centre (radius).
This module builds those pieces (:func:`pieces`), finds their strict local extrema
(:func:`extrema`) and turns extrema into the step function a squeeze or push induces
(:class:`SqueezeFunction`, with its period).  See docs/squeeze.md.

Decisions use :data:`REL_TOL`, relative to the size of the part.
"""

from __future__ import annotations

import math

import numpy as np

from mplan.runtime.squeeze_physics import REL_TOL, TWO_PI

from .part_model import DegeneratePart

__all__ = ["Piecewise", "pieces", "extrema", "SqueezeFunction"]


class Piecewise:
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


def pieces(h: np.ndarray, period: float, center=None):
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


def _sign_sequence(f: Piecewise) -> np.ndarray:
    """Derivative signs at both ends of every piece (0 within the tolerance), in order."""
    breaks, w, tol = f.breaks, f.w, f.tol
    a, b = breaks[:-1], breaks[1:]
    dl = -w[:, 0] * np.sin(a) + w[:, 1] * np.cos(a)
    dr = -w[:, 0] * np.sin(b) + w[:, 1] * np.cos(b)
    seq = np.empty(2 * len(w), dtype=int)
    seq[0::2] = np.sign(dl) * (np.abs(dl) > tol)
    seq[1::2] = np.sign(dr) * (np.abs(dr) > tol)
    return seq


def _minimum_between(f: Piecewise, p: int, q: int) -> float:
    """The lowest breakpoint crossed between sign entries p and q (a - to + change)."""
    breaks, n = f.breaks, len(f.w)
    ks = [(e + 1) // 2 for e in range(p, q) if e % 2 == 1]
    if not ks:
        ks = [(q + 1) // 2]
    ang = np.array([breaks[k % n] + f.period * (k // n) for k in ks])
    vals = f.evaluate(ang)
    return float(ang[int(np.argmin(vals))])


def _maximum_between(f: Piecewise, p: int, q: int) -> float:
    """The highest smooth peak of the pieces spanned by sign entries p to q (+ to -)."""
    breaks, w, n = f.breaks, f.w, len(f.w)
    best, best_val = None, -math.inf
    for jj in range(p // 2, q // 2 + 1):
        j, lap = jj % n, f.period * (jj // n)
        lo, hi = breaks[j], breaks[j + 1]
        pw = math.atan2(w[j, 1], w[j, 0])
        pw += TWO_PI * round((0.5 * (lo + hi) - pw) / TWO_PI)
        pw = min(max(pw, lo), hi)
        val = w[j, 0] * math.cos(pw) + w[j, 1] * math.sin(pw)
        if val > best_val:
            best, best_val = pw + lap, val
    return float(best)


def extrema(f: Piecewise):
    """Strict local minima and maxima of a piecewise sinusoid, alternating, lifted.

    Every piece is concave (f > 0), so its derivative decreases; at a breakpoint the
    derivative jumps up.  Derivative signs at the piece ends are classified with
    the size-relative tolerance; a minimum is a - to + change of sign (at a
    breakpoint), a maximum a + to - change (a smooth peak inside a piece).  A zero
    derivative next to a breakpoint is an inflection (e.g. the legs of a right
    triangle), not an extremum.
    """
    n = len(f.w)
    seq = _sign_sequence(f)
    nz = np.flatnonzero(seq)
    if nz.size == 0:
        raise DegeneratePart("support function is constant: no stable orientation")
    s = seq[nz]
    trans = np.flatnonzero(s != np.roll(s, -1))
    if trans.size < 2:
        raise DegeneratePart("support function has no strict extrema")
    nxt = np.roll(nz, -1)
    mins: list[float] = []
    maxs: list[float] = []
    for t in trans:
        p, q = int(nz[t]), int(nxt[t])
        if q <= p:
            q += 2 * n
        if s[t] < 0:  # minimum at one of the breakpoints crossed between entries p and q
            mins.append(_minimum_between(f, p, q))
        else:  # maximum inside one of the pieces spanned
            maxs.append(_maximum_between(f, p, q))
    b0, period = f.breaks[0], f.period
    mins_a = np.sort(np.mod(np.array(mins) - b0, period) + b0)
    maxs_a = np.sort(np.mod(np.array(maxs) - b0, period) + b0)
    return mins_a, maxs_a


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
