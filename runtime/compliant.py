"""Event-driven compliant-motion simulator for a point robot (the verifier's and simulator's physics).

Model (normative, see docs/runtime.md): commanded direction u; nature picks the actual direction
v in K = [u - theta, u + theta], piecewise constant, and may switch at any moment. Unit speed in
free space. On an edge (normal n into free space, alpha = atan(mu)):

* v.n > 0 breaks contact; v.n = 0 slides with v;
* v.n < 0 and angle(v, -n) <= alpha sticks;
* otherwise slides along the edge, in the direction of v's tangential part, at speed
  |v.t| - mu |v.n| (generalized damper, B = I; `mechanics.sliding_velocity`).

At a convex obstacle vertex (or a flat one) the robot leaves into free space if v points into
either incident half-plane, sticks if it can stick on either incident edge under v, and
otherwise slides away from the vertex along the incident edge with the larger sliding speed.
At a concave corner of free space it leaves if v points strictly into the corner's free cone,
sticks iff -v lies in the convex hull of the two friction cones, and otherwise slides out along
the edge the motion favours (larger sliding speed away from the corner); if no edge lets it
slide away it is jammed (stuck).

Within one interval of constant v the motion is exact: ray casting against all edges (numpy),
sliding to the end vertex, vertex decision, and so on until the interval's time is used up or
the robot sticks. Only this module's own state (position + contact) is carried between
intervals.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import shapely
import shapely.ops
from shapely.geometry import LineString, Point
from shapely.geometry.base import BaseGeometry
from shapely.ops import unary_union

from .mechanics import (
    BREAK,
    SLIDE_BACKWARD,
    SLIDE_FORWARD,
    STICK,
    can_stick_at_vertex,
    can_stick_on_edge,
    contact_mode,
    corner_reaction_cone,
    sliding_velocity,
    sticking_edges,
    sticking_vertices,
    wrap_angle,
)
from .world import World

NATURES = ("random", "extremes", "adversarial")

#: Maximum number of zero-duration events (vertex decisions, contact changes) in one interval
#: before the robot is declared jammed. Real motions need a handful.
MAX_EVENTS = 64


# --------------------------------------------------------------------------------------------
# Contacts and world geometry as arrays


@dataclass(frozen=True)
class Contact:
    """Where the robot touches the boundary: kind "edge" (index into world.edges) or "vertex"
    (index into world.vertices)."""

    kind: str
    index: int


class _Geom:
    """Per-world arrays for vectorised ray casting and contact detection (cached per world)."""

    def __init__(self, world: World):
        edges = world.edges
        self.world = world
        self.A = np.array([e.a for e in edges], dtype=float).reshape(-1, 2)
        self.B = np.array([e.b for e in edges], dtype=float).reshape(-1, 2)
        self.D = self.B - self.A
        self.L = np.hypot(self.D[:, 0], self.D[:, 1])
        self.N = np.array([e.normal for e in edges], dtype=float).reshape(-1, 2)
        self.T = np.array([e.tangent for e in edges], dtype=float).reshape(-1, 2)
        self.V = np.array([v.point for v in world.vertices], dtype=float).reshape(-1, 2)
        self.vertex_at_a = {v.outgoing: i for i, v in enumerate(world.vertices)}
        self.vertex_at_b = {v.incoming: i for i, v in enumerate(world.vertices)}
        self.eps = world.tolerance * 10.0


_GEOM_CACHE: dict[int, tuple[World, _Geom]] = {}


def _geom(world: World) -> _Geom:
    hit = _GEOM_CACHE.get(id(world))
    if hit is not None and hit[0] is world:
        return hit[1]
    g = _Geom(world)
    if len(_GEOM_CACHE) > 64:
        _GEOM_CACHE.clear()
    _GEOM_CACHE[id(world)] = (world, g)
    return g


def locate_contact(world: World, position) -> Contact | None:
    """The boundary feature the point touches (within 10 tolerances): a vertex first, then an edge."""
    g = _geom(world)
    p = np.asarray(position, dtype=float)
    if len(g.V):
        dv = np.hypot(g.V[:, 0] - p[0], g.V[:, 1] - p[1])
        i = int(np.argmin(dv))
        if dv[i] <= g.eps:
            return Contact("vertex", i)
    if len(g.A):
        t = np.clip(((p - g.A) * g.D).sum(axis=1) / np.maximum(g.L**2, 1e-300), 0.0, 1.0)
        q = g.A + t[:, None] * g.D
        d = np.hypot(q[:, 0] - p[0], q[:, 1] - p[1])
        i = int(np.argmin(d))
        if d[i] <= g.eps:
            return Contact("edge", i)
    return None


def ray_cast(world: World, position, v_angle: float) -> tuple[float, int, float]:
    """First edge hit by the ray p + s v (s > eps) approaching it from free space.

    Returns (s, edge index, parameter t along the edge in [0, 1]); s = inf, -1 if none.
    """
    g = _geom(world)
    if not len(g.A):
        return math.inf, -1, 0.0
    p = np.asarray(position, dtype=float)
    v = np.array([math.cos(v_angle), math.sin(v_angle)])
    approaching = (g.N @ v) < -1e-12
    denom = v[0] * g.D[:, 1] - v[1] * g.D[:, 0]
    ap = g.A - p
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (ap[:, 0] * g.D[:, 1] - ap[:, 1] * g.D[:, 0]) / denom
        t = (ap[:, 0] * v[1] - ap[:, 1] * v[0]) / denom
    t_tol = g.eps / np.maximum(g.L, 1e-300)
    ok = approaching & (np.abs(denom) > 1e-15 * g.L) & (s > g.eps) & (t >= -t_tol) & (t <= 1 + t_tol)
    if not ok.any():
        return math.inf, -1, 0.0
    s = np.where(ok, s, np.inf)
    i = int(np.argmin(s))
    return float(s[i]), i, float(np.clip(t[i], 0.0, 1.0))


# --------------------------------------------------------------------------------------------
# Exact motion under a constant direction


def _dot(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1]


def _vertex_decision(world: World, vidx: int, v_angle: float):
    """What the robot at vertex `vidx` does under v.

    Returns ("free", None), ("stick", None) or ("slide", (edge_index, sign)) where sign = +1
    slides along +tangent (away from the vertex on the outgoing edge) and -1 along -tangent
    (away from the vertex on the incoming edge).
    """
    alpha = world.friction_angle
    vert = world.vertices[vidx]
    e_in, e_out = world.edges[vert.incoming], world.edges[vert.outgoing]
    v = (math.cos(v_angle), math.sin(v_angle))
    vn_in, vn_out = _dot(v, e_in.normal), _dot(v, e_out.normal)
    tol = 1e-9
    if vert.kind == "concave":
        if vn_in > tol and vn_out > tol:
            return "free", None
        hull = corner_reaction_cone(e_in, e_out, alpha)
        if hull.contains(v_angle + math.pi) and (vn_in < -tol or vn_out < -tol):
            return "stick", None
    else:
        if vn_in > tol or vn_out > tol:
            return "free", None
        if contact_mode(v_angle, e_in, alpha) == STICK or contact_mode(v_angle, e_out, alpha) == STICK:
            return "stick", None
    # Slide away from the vertex: backward on the incoming edge or forward on the outgoing one.
    options = []
    if vn_in <= tol and contact_mode(v_angle, e_in, alpha) == SLIDE_BACKWARD:
        w = sliding_velocity(v_angle, e_in, alpha)
        options.append((math.hypot(*w), e_in.index, -1))
    if vn_out <= tol and contact_mode(v_angle, e_out, alpha) == SLIDE_FORWARD:
        w = sliding_velocity(v_angle, e_out, alpha)
        options.append((math.hypot(*w), e_out.index, 1))
    options = [o for o in options if o[0] > 1e-12]
    if not options:
        return "stick", None
    _speed, eidx, sign = max(options)
    return "slide", (eidx, sign)


def _slide(g, e, sign: int, speed: float, p, t: float, remaining: float, duration: float, pts):
    """Slide along edge `e` toward its end (b if sign > 0, else a) at `speed`, for at most
    `remaining` time. Appends the waypoint; returns (position, time, reached the end)."""
    end = e.b if sign > 0 else e.a
    dist = math.hypot(end[0] - p[0], end[1] - p[1])
    if dist / speed > remaining and dist - speed * remaining > g.eps:
        s = speed * remaining
        p = (p[0] + sign * e.tangent[0] * s, p[1] + sign * e.tangent[1] * s)
        pts.append((duration, p[0], p[1]))
        return p, duration, False
    t += dist / speed
    p = (float(end[0]), float(end[1]))
    pts.append((t, p[0], p[1]))
    return p, t, True


def _advance(world: World, position, contact: Contact | None, v_angle: float, duration: float,
             break_on_contact: bool = False):
    """Exact motion for `duration` under constant v.

    Returns (waypoints [(t, x, y), ...] starting at (0, p), final contact, stuck: bool) where
    stuck means the robot ended the interval at rest (velocity zero under v). With
    `break_on_contact` the motion also ends early, right after free flight makes a new contact
    (so that a nature can re-decide at every contact).
    """
    g = _geom(world)
    alpha = world.friction_angle
    p = (float(position[0]), float(position[1]))
    if contact is None:
        contact = locate_contact(world, p)
    t = 0.0
    pts = [(0.0, p[0], p[1])]
    v = (math.cos(v_angle), math.sin(v_angle))
    events = 0
    while t < duration:
        events += 1
        if events > MAX_EVENTS:
            return pts, contact, True
        remaining = duration - t
        if contact is not None and contact.kind == "edge":
            e = world.edges[contact.index]
            mode = contact_mode(v_angle, e, alpha)
            if mode == BREAK:
                contact = None
                continue
            if mode == STICK:
                return pts, contact, True
            w = sliding_velocity(v_angle, e, alpha)
            speed = math.hypot(*w)
            if speed <= 1e-12:
                return pts, contact, True
            sign = 1 if mode == SLIDE_FORWARD else -1
            p, t, at_end = _slide(g, e, sign, speed, p, t, remaining, duration, pts)
            if not at_end:
                break
            contact = Contact("vertex", g.vertex_at_b[e.index] if sign > 0 else g.vertex_at_a[e.index])
            continue
        if contact is not None and contact.kind == "vertex":
            what, arg = _vertex_decision(world, contact.index, v_angle)
            if what == "stick":
                return pts, contact, True
            if what == "slide":
                eidx, sign = arg
                e = world.edges[eidx]
                w = sliding_velocity(v_angle, e, alpha)
                speed = math.hypot(*w)
                p, t, at_end = _slide(g, e, sign, speed, p, t, remaining, duration, pts)
                if not at_end:
                    contact = Contact("edge", eidx)
                    break
                contact = Contact("vertex", g.vertex_at_b[eidx] if sign > 0 else g.vertex_at_a[eidx])
                continue
            contact = None  # leaves into free space
            s, eidx, et = ray_cast(world, p, v_angle)
        else:
            s, eidx, et = ray_cast(world, p, v_angle)
        # free flight
        if s >= remaining:
            p = (p[0] + v[0] * remaining, p[1] + v[1] * remaining)
            t = duration
            pts.append((t, p[0], p[1]))
            break
        e = world.edges[eidx]
        p = (e.a[0] + et * (e.b[0] - e.a[0]), e.a[1] + et * (e.b[1] - e.a[1]))
        t += s
        pts.append((t, p[0], p[1]))
        if et * e.length <= g.eps:
            contact = Contact("vertex", g.vertex_at_a[eidx])
            p = tuple(world.vertices[contact.index].point)
        elif (1.0 - et) * e.length <= g.eps:
            contact = Contact("vertex", g.vertex_at_b[eidx])
            p = tuple(world.vertices[contact.index].point)
        else:
            contact = Contact("edge", eidx)
        if break_on_contact:
            return pts, contact, False
    # At the end of the interval the robot may be at rest without having used an event.
    return pts, contact, False


def advance(world: World, position, contact: Contact | None, v_angle: float, duration: float):
    """Move exactly for `duration` under constant actual direction v.

    Returns (new_position (x, y), moved: bool, contact). `moved` is False iff the robot did not
    change position during the interval (it was stuck from the start).
    """
    pts, contact, _stuck = _advance(world, position, contact, v_angle, duration)
    x0, y0 = pts[0][1], pts[0][2]
    x1, y1 = pts[-1][1], pts[-1][2]
    moved = any(math.hypot(q[1] - x0, q[2] - y0) > world.tolerance for q in pts)
    return (x1, y1), moved, contact


@dataclass
class CompliantState:
    """Mutable state of one robot: position, current contact, elapsed time."""

    position: tuple[float, float]
    contact: Contact | None = None
    time: float = 0.0

    advance = staticmethod(advance)

    def step(self, world: World, v_angle: float, duration: float) -> bool:
        """Advance this state in place; returns whether the robot moved."""
        self.position, moved, self.contact = advance(world, self.position, self.contact, v_angle, duration)
        self.time += duration
        return moved


# --------------------------------------------------------------------------------------------
# Sticking geometry and nature choices


@lru_cache(maxsize=128)
def sticking_geometry(world: World, u: float) -> BaseGeometry:
    """Points where the robot can stick under command u: sticking edges (segments) and vertices.

    Cached: the same (immutable) geometry is returned for the same world and command."""
    parts = [LineString([e.a, e.b]) for e in sticking_edges(world, u)]
    pts = [Point(v.point) for v in sticking_vertices(world, u)]
    if not parts and not pts:
        return shapely.GeometryCollection()
    return unary_union(parts + pts)


def _clamp_into_cone(angle: float, u: float, theta: float) -> float:
    d = wrap_angle(angle - u)
    return u + max(-theta, min(theta, d))


def can_stick_at(world: World, contact: Contact | None, u: float) -> bool:
    """Some v in K sticks the robot at this contact."""
    if contact is None:
        return False
    theta, alpha = world.control_error, world.friction_angle
    if contact.kind == "edge":
        return can_stick_on_edge(world.edges[contact.index], u, theta, alpha)
    return can_stick_at_vertex(world, world.vertices[contact.index], u, theta, alpha)


def sticking_direction(world: World, contact: Contact, u: float) -> float:
    """A direction v in K that sticks at the contact (call only if `can_stick_at`)."""
    theta, alpha = world.control_error, world.friction_angle
    if contact.kind == "edge":
        e = world.edges[contact.index]
        return _clamp_into_cone(e.normal_angle + math.pi, u, theta)
    vert = world.vertices[contact.index]
    e_in, e_out = world.edges[vert.incoming], world.edges[vert.outgoing]
    if vert.kind == "concave":
        hull = corner_reaction_cone(e_in, e_out, alpha)
        cands = [_clamp_into_cone(hull.center + math.pi, u, theta)]
    else:
        cands = [_clamp_into_cone(e.normal_angle + math.pi, u, theta) for e in (e_in, e_out)]
    for c in cands + [u - theta, u + theta, u]:
        what, _ = _vertex_decision(world, contact.index, c)
        if what == "stick":
            return c
    return cands[0]


@dataclass
class Nature:
    """Chooses v in K and how long to hold it.

    * "random": v uniform in K, held for an exponential time (mean `switch_time`).
    * "extremes": v = u - theta or u + theta with probability 1/2, exponential holding time.
    * "adversarial": in contact where some v in K sticks, picks such a v (the direction of K
      closest to the inward normal / the corner's reaction hull), so the run sticks wherever
      sticking is possible; elsewhere picks the extreme of K (u +- theta) that makes the least
      progress toward the `stop` set (smaller component toward its nearest point; while sliding,
      the one whose tangential motion is away from it or slower), re-deciding every
      `switch_time / 4`; without a `stop` set it behaves like "extremes" outside sticking
      contacts.
    """

    kind: str
    u: float
    theta: float
    rng: np.random.Generator
    switch_time: float
    stop: BaseGeometry | None = None
    _cache: dict = field(default_factory=dict)

    def choose(self, world: World, position, contact: Contact | None) -> tuple[float, float]:
        u, th = self.u, self.theta
        hold = float(self.rng.exponential(self.switch_time))
        if self.kind == "random":
            return float(u + self.rng.uniform(-th, th)), hold
        if self.kind == "extremes":
            return float(u + (th if self.rng.random() < 0.5 else -th)), hold
        # adversarial
        if can_stick_at(world, contact, u):
            return sticking_direction(world, contact, u), self.switch_time
        if self.stop is None or th == 0.0:
            return float(u + (th if self.rng.random() < 0.5 else -th)), hold
        q = shapely.ops.nearest_points(self.stop, Point(position))[0]
        to = (q.x - position[0], q.y - position[1])
        best, best_score = u, math.inf
        for c in (u - th, u + th):
            if contact is not None and contact.kind == "edge":
                w = sliding_velocity(c, world.edges[contact.index], world.friction_angle)
            else:
                w = (math.cos(c), math.sin(c))
            score = w[0] * to[0] + w[1] * to[1]
            if score < best_score:
                best, best_score = c, score
        return float(best), self.switch_time / 4.0


# --------------------------------------------------------------------------------------------
# Batch simulation


@dataclass
class SimResult:
    final_positions: np.ndarray  # (N, 2)
    stuck: np.ndarray  # (N,) bool: ended stuck (velocity zero under the nature's choice)
    times: np.ndarray  # (N,) time of stop
    touched: np.ndarray | None  # (N,) bool: touched the `stop` set, if given
    paths: list[np.ndarray] | None  # polylines (M, 2) per run if record_paths


def _first_touch(pts, stop_buf: BaseGeometry):
    """First time along the waypoint polyline at which it enters `stop_buf`, or None."""
    if stop_buf.contains(Point(pts[0][1], pts[0][2])) or stop_buf.touches(Point(pts[0][1], pts[0][2])):
        return pts[0][0], (pts[0][1], pts[0][2])
    for (t0, x0, y0), (t1, x1, y1) in zip(pts, pts[1:], strict=False):
        seg_len = math.hypot(x1 - x0, y1 - y0)
        if seg_len <= 0.0:
            continue
        seg = LineString([(x0, y0), (x1, y1)])
        if not seg.intersects(stop_buf):
            continue
        inter = seg.intersection(stop_buf)
        coords = shapely.get_coordinates(inter)
        d = min(seg.project(Point(c)) for c in coords) if len(coords) else 0.0
        f = d / seg_len
        return t0 + f * (t1 - t0), (x0 + f * (x1 - x0), y0 + f * (y1 - y0))
    return None


def simulate(
    world: World,
    starts: np.ndarray,
    u: float,
    *,
    nature: str = "random",
    rng=None,
    max_time: float | None = None,
    stop: BaseGeometry | None = None,
    record_paths: bool = False,
    switch_time: float | None = None,
) -> SimResult:
    """Simulate N runs from `starts` (N, 2) under command u and the given nature.

    A run ends when it sticks (zero velocity under the nature's current choice; the adversarial
    nature picks a sticking direction wherever one exists in K), when it touches `stop`
    (distance <= 10 tolerances), or at `max_time` (default 10 x the world's diagonal).
    `switch_time` is the mean holding time of a direction (default 5% of the diagonal).
    """
    if nature not in NATURES:
        raise ValueError(f"unknown nature {nature!r}; expected one of {NATURES}")
    rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    starts = np.asarray(starts, dtype=float).reshape(-1, 2)
    n = len(starts)
    max_time = 10.0 * world.size if max_time is None else float(max_time)
    switch_time = 0.05 * world.size if switch_time is None else float(switch_time)
    stop_buf = stop.buffer(world.tolerance * 10.0) if stop is not None else None
    nat = Nature(nature, u, world.control_error, rng, switch_time, stop)
    finals = np.zeros((n, 2))
    stuck = np.zeros(n, dtype=bool)
    times = np.zeros(n)
    touched = np.zeros(n, dtype=bool) if stop is not None else None
    paths: list[np.ndarray] | None = [] if record_paths else None
    for i in range(n):
        p = (float(starts[i, 0]), float(starts[i, 1]))
        contact = locate_contact(world, p)
        t = 0.0
        path = [p]
        if stop_buf is not None and stop_buf.intersects(Point(p)):
            touched[i] = True
        while not (touched is not None and touched[i]) and t < max_time:
            v, hold = nat.choose(world, p, contact)
            hold = min(max(hold, world.tolerance), max_time - t)
            pts, contact, is_stuck = _advance(world, p, contact, v, hold, nature == "adversarial")
            if stop_buf is not None:
                hit = _first_touch(pts, stop_buf)
                if hit is not None:
                    th, q = hit
                    keep = [(x, y) for (tt, x, y) in pts[1:] if tt < th]
                    path.extend(keep)
                    path.append(q)
                    p, t = q, t + th
                    touched[i] = True
                    break
            path.extend((x, y) for (_, x, y) in pts[1:])
            p = (pts[-1][1], pts[-1][2])
            t += pts[-1][0]
            if is_stuck:
                stuck[i] = True
                break
        finals[i] = p
        times[i] = t
        if paths is not None:
            paths.append(np.array(path))
    return SimResult(finals, stuck, times, touched, paths)


__all__ = [
    "Contact",
    "CompliantState",
    "Nature",
    "NATURES",
    "SimResult",
    "advance",
    "can_stick_at",
    "locate_contact",
    "ray_cast",
    "simulate",
    "sticking_direction",
    "sticking_geometry",
]
