"""The arrangement engine of the reach solvers: the cells of the critical-ray arrangement for
one command u and the motion graph between them (see docs/preimage.md).

Critical points (free-space vertices, goal and start vertices and endpoints) cast rays in the
reversed extreme directions -(u +- theta) (forward mode: +(u +- theta)), reflected recursively
where they land inside an edge. The rays are noded with the edges and the goal and start
boundaries (shapely snap rounding) and polygonized; the cells are the free faces, the edge
pieces, the free-space vertices and, for a degenerate cone (theta = 0), the tracks and landings.
Cells are linked by the motions the mechanics allow (a face exits across a side when some v in
K crosses it; a face pushes into an edge piece; an edge piece breaks contact into its face and
slides along the edge in its possible directions; vertices stick, slide off or leave into the
face sectors met by K). `backprojection.py` and `forward.py` read SB and FP off the graph.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import GeometryCollection, LineString, Point, Polygon
from shapely.geometry.base import BaseGeometry

from mplan.runtime import mechanics as mech
from mplan.runtime.world import World

from .geometry import EMPTY, grid_size, split_geometry

__all__ = ["MAX_RAY_ROUNDS", "Arrangement", "ArrangementTooLarge", "build_arrangement",
           "is_degenerate_cone", "ray_budget", "segment_budget"]

#: Work budget of one arrangement (docs/preimage.md): rays cast (reflections included) per
#: critical ray, with a floor for small scenes (ordinary scenes cast 1 to 3 per critical ray);
#: rounds of reflections (a control error near 90 deg bounces rays about 1 / (90 deg - theta)
#: times); noded segments per free-space edge, with a floor.
RAYS_PER_CRITICAL_RAY = 50
MIN_RAY_BUDGET = 2_000
MAX_RAY_ROUNDS = 200
SEGMENTS_PER_EDGE = 100
MIN_SEGMENT_BUDGET = 100_000


# --------------------------------------------------------------------------------------------
# Geometry helpers


def is_degenerate_cone(world: World) -> bool:
    """Whether the control cone is one ray for the arrangement: its two extreme rays part by
    less than 1,000 snap-grid steps across the whole scene (theta = 0 exactly, or below about
    1e-7 rad), so they cannot bound faces of their own."""
    return 2.0 * world.control_error * world.size <= 1e3 * grid_size(world)


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def _sector_meets(start, width, lo, hi, eps=1e-9):
    """Does the open CCW sector (start, start + width) meet the closed arc [lo, hi]?

    A proper arc must overlap it by more than `eps` (sides along cast rays are exactly extreme
    directions, rounded by up to eps); a single direction (lo == hi, a degenerate cone) must
    lie inside it by more than eps: along a side it runs on the side's track, not in the face."""
    two_pi = 2 * math.pi
    a = (lo - start) % two_pi
    span = hi - lo
    if span <= 0.0:
        return eps < a < width - eps
    return a < width - eps or a + span > two_pi + eps


# --------------------------------------------------------------------------------------------
# The arrangement and its cell graph


@dataclass
class Arrangement:
    """Cells of the ray arrangement for one command and the motion graph between them.

    Cells 0..F-1 are faces (`faces`), F..F+P-1 edge pieces (`pieces`: (edge index, LineString)),
    then the free-space vertices (`world.vertices` order), then, for a degenerate cone only, the
    tracks (`tracks`: segments along u inside free space, each one trajectory) and landings
    (`landings`: points inside edges where a track ends), then one goal sink.
    """

    world: World
    u: float
    faces: list[Polygon]
    pieces: list[tuple[int, LineString]]
    n_vertices: int
    succ: list[list[int]]
    goal: np.ndarray  # bool per cell
    start: np.ndarray  # bool per cell
    bad: np.ndarray  # bool per cell (sticking, not goal)
    stick: np.ndarray  # bool per cell: sticking possible (goal or not)
    n_rays: int = 0
    info: dict = field(default_factory=dict)
    tracks: list[LineString] = field(default_factory=list)
    landings: list[Point] = field(default_factory=list)

    @property
    def n_faces(self) -> int:
        return len(self.faces)

    @property
    def n_pieces(self) -> int:
        return len(self.pieces)

    @property
    def n_cells(self) -> int:
        return len(self.succ)

    def cell_geometry(self, c: int) -> BaseGeometry:
        f, p = self.n_faces, self.n_pieces
        if c < f:
            return self.faces[c]
        if c < f + p:
            return self.pieces[c - f][1]
        if c < f + p + self.n_vertices:
            return Point(self.world.vertices[c - f - p].point)
        c -= f + p + self.n_vertices
        if c < len(self.tracks):
            return self.tracks[c]
        c -= len(self.tracks)
        return self.landings[c] if c < len(self.landings) else EMPTY

    def geometry_of(self, mask: np.ndarray) -> tuple[list[Polygon], list[LineString], list[Point]]:
        f, p = self.n_faces, self.n_pieces
        idx = np.flatnonzero(mask)
        polys = [self.faces[i] for i in idx if i < f]
        lines = [self.pieces[i - f][1] for i in idx if f <= i < f + p]
        pts = [Point(self.world.vertices[i - f - p].point) for i in idx
               if f + p <= i < f + p + self.n_vertices]
        t0 = f + p + self.n_vertices
        l0 = t0 + len(self.tracks)
        lines += [self.tracks[i - t0] for i in idx if t0 <= i < l0]
        pts += [self.landings[i - l0] for i in idx if l0 <= i < l0 + len(self.landings)]
        return polys, lines, pts

    def forward_closure(self, seeds: np.ndarray) -> np.ndarray:
        seen = seeds.copy()
        q = deque(np.flatnonzero(seeds).tolist())
        while q:
            c = q.popleft()
            for d in self.succ[c]:
                if not seen[d]:
                    seen[d] = True
                    q.append(d)
        return seen

    def backward_closure(self, seeds: np.ndarray, absorbing: np.ndarray) -> np.ndarray:
        """Cells from which a seed cell is reachable without passing through an absorbing cell."""
        pred: list[list[int]] = [[] for _ in range(self.n_cells)]
        for c, ss in enumerate(self.succ):
            if absorbing[c]:
                continue
            for d in ss:
                pred[d].append(c)
        seen = seeds.copy()
        q = deque(np.flatnonzero(seeds).tolist())
        while q:
            c = q.popleft()
            for d in pred[c]:
                if not seen[d]:
                    seen[d] = True
                    q.append(d)
        return seen


def _edge_arrays(world: World):
    edges = world.edges
    A = np.array([e.a for e in edges], dtype=float).reshape(-1, 2)
    B = np.array([e.b for e in edges], dtype=float).reshape(-1, 2)
    N = np.array([e.normal for e in edges], dtype=float).reshape(-1, 2)
    return A, B, N


def _snap_vertex_landings(ends, j, s, A, B, tol) -> np.ndarray:
    """Rays landing within 10 tol of an edge's end land on that vertex: move their ends onto it
    exactly. Returns which rays land on a vertex (they reflect nowhere: the vertex casts its
    own rays)."""
    on = np.zeros(len(ends), bool)
    hit = np.flatnonzero(j >= 0)
    if len(hit) == 0:
        return on
    jj, ss = j[hit], s[hit]
    length = np.hypot(*(B[jj] - A[jj]).T)
    at_a = ss * length <= 10 * tol
    at_b = ~at_a & ((1 - ss) * length <= 10 * tol)
    ends[hit[at_a]] = A[jj[at_a]]
    ends[hit[at_b]] = B[jj[at_b]]
    on[hit[at_a | at_b]] = True
    return on


class ArrangementTooLarge(Exception):
    """One arrangement exceeds its work budget; the message says which and by how much."""

    def __init__(self, u: float, mode: str, what: str):
        self.u, self.mode = u, mode
        kind = "strong backprojection" if mode == "backward" else "forward projection"
        super().__init__(f"the {kind} under {math.degrees(u):g} deg {what}")


def ray_budget(n_critical_rays: int) -> int:
    """Most rays (reflections included) one arrangement may cast."""
    return max(MIN_RAY_BUDGET, RAYS_PER_CRITICAL_RAY * n_critical_rays)


def segment_budget(n_edges: int) -> int:
    """Most noded segments one arrangement may have."""
    return max(MIN_SEGMENT_BUDGET, SEGMENTS_PER_EDGE * n_edges)


def _cast_rays(world, free, crit_arr, dirs, mode, sticking_edge, gl_hit, u):
    """Cast the critical rays and, round by round, their reflections: (segments, rays, rounds).

    Raises ArrangementTooLarge past `ray_budget` (rays at nearly right angles to u bounce
    between walls about 1 / (90 deg - theta) times)."""
    A, B, N = _edge_arrays(world)
    tol, g = world.tolerance, grid_size(world)
    origins = np.repeat(crit_arr, len(dirs), axis=0)
    rdirs = np.tile(dirs, (len(crit_arr), 1))
    ext = 20.0 * g
    segs: list[np.ndarray] = []
    seen_hits: set[tuple[int, int]] = set()
    n_rays = 0
    first = True
    budget = ray_budget(len(origins))
    rounds = 0
    while len(origins):
        n_rays += len(origins)
        rounds += 1
        if n_rays > budget or rounds > MAX_RAY_ROUNDS:
            over = f"more than {budget} rays" if n_rays > budget else \
                f"more than {MAX_RAY_ROUNDS} rounds of reflections"
            raise ArrangementTooLarge(
                u, mode, f"needs {over} ({n_rays} rays cast in {rounds} rounds; its budget: "
                f"{budget} rays, {RAYS_PER_CRITICAL_RAY} per critical ray or at least "
                f"{MIN_RAY_BUDGET}, and {MAX_RAY_ROUNDS} rounds)")
        t, j, s = _cast(origins, rdirs, A, B, tol, 2.0 * world.size)
        t = np.where(np.isfinite(t), t, 2.0 * world.size)
        ends = origins + rdirs * t[:, None]
        on_vertex = _snap_vertex_landings(ends, j, s, A, B, tol)
        mids = origins + rdirs * (0.5 * t)[:, None]
        keep = shapely.intersects_xy(free, mids[:, 0], mids[:, 1])
        if first:
            # rays of critical points leave from the point itself
            starts_ = origins
            first = False
        else:
            starts_ = origins - rdirs * ext
        # past an edge by a few grid steps so that noding meets it; a ray ending on a vertex
        # ends there exactly (overshooting would poke a sliver into free space)
        tips = np.where(on_vertex[:, None], ends, ends + rdirs * ext)
        seg = np.stack([starts_, tips], axis=1)[keep]
        segs.append(seg)
        # reflections: a ray landing inside an edge starts reversed/forward rays there
        new_o, new_d = [], []
        for idx in np.flatnonzero(keep & (j >= 0) & ~on_vertex):
            jj = int(j[idx])
            ss = float(s[idx])
            if mode == "backward" and sticking_edge[jj]:
                continue  # the whole edge is bad (or goal): no change of D along it here
            h = ends[idx]
            if mode == "backward" and not gl_hit.is_empty and \
                    shapely.intersects_xy(gl_hit, h[0], h[1]):
                continue
            key = (jj, int(round(ss * 1e9)))
            if key in seen_hits:
                continue
            seen_hits.add(key)
            for w in dirs:
                if w[0] * N[jj, 0] + w[1] * N[jj, 1] > 1e-9:
                    new_o.append(h)
                    new_d.append(w)
        origins = np.array(new_o, dtype=float).reshape(-1, 2)
        rdirs = np.array(new_d, dtype=float).reshape(-1, 2)
    ray_segs = np.concatenate(segs) if segs else np.zeros((0, 2, 2))
    return ray_segs, n_rays, rounds


def _cast(origins: np.ndarray, dirs: np.ndarray, A: np.ndarray, B: np.ndarray, tmin: float,
          length: float):
    """First edge hit (tmin < t <= length) of each ray: (t, edge index, edge parameter s).

    Candidate (ray, edge) pairs come from an STRtree query of the ray segments; the hit
    parameters are then solved exactly in numpy."""
    k = len(origins)
    out_t = np.full(k, np.inf)
    out_j = np.full(k, -1, dtype=np.int64)
    out_s = np.zeros(k)
    if k == 0 or len(A) == 0:
        return out_t, out_j, out_s
    tree = _edge_tree(A, B)
    rays = shapely.linestrings(np.stack([origins, origins + dirs * length], axis=1))
    ri, ej = tree.query(rays, predicate="intersects")
    if len(ri) == 0:
        return out_t, out_j, out_s
    Org, W = origins[ri], dirs[ri]
    Aj, D = A[ej], B[ej] - A[ej]
    den = W[:, 0] * D[:, 1] - W[:, 1] * D[:, 0]
    AOx, AOy = Aj[:, 0] - Org[:, 0], Aj[:, 1] - Org[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (AOx * D[:, 1] - AOy * D[:, 0]) / den
        s = (AOx * W[:, 1] - AOy * W[:, 0]) / den
    ok = (np.abs(den) > 1e-14) & (s >= -1e-12) & (s <= 1 + 1e-12) & (t > tmin)
    t = np.where(ok, t, np.inf)
    order = np.lexsort((t, ri))
    ri_s = ri[order]
    firsts = order[np.r_[True, ri_s[1:] != ri_s[:-1]]]
    rr = ri[firsts]
    out_t[rr] = t[firsts]
    out_j[rr] = ej[firsts]
    out_s[rr] = s[firsts]
    out_j[~np.isfinite(out_t)] = -1
    return out_t, out_j, out_s


_TREE_CACHE: dict = {}


def _edge_tree(A: np.ndarray, B: np.ndarray):
    key = (A.tobytes(), B.tobytes())
    tree = _TREE_CACHE.get(key)
    if tree is None:
        if len(_TREE_CACHE) > 32:
            _TREE_CACHE.clear()
        tree = shapely.STRtree(shapely.linestrings(np.stack([A, B], axis=1)))
        _TREE_CACHE[key] = tree
    return tree


def build_arrangement(world: World, u: float, *, mode: str, goal: BaseGeometry | None = None,
                      start: BaseGeometry | None = None) -> Arrangement:
    """Arrangement of edges, goal/start boundaries and the critical rays for command u.

    mode "backward": rays along -(u +- theta) (strong backprojections);
    mode "forward": rays along +(u +- theta) (forward projections).
    """
    theta, alpha = world.control_error, world.friction_angle
    if not theta < math.pi / 2:
        raise ValueError("control error must be below 90 degrees")
    free = world.free_space
    shapely.prepare(free)
    tol = world.tolerance
    g = grid_size(world)
    sign = -1.0 if mode == "backward" else 1.0
    degenerate = is_degenerate_cone(world)
    gtheta = 0.0 if degenerate else theta  # the cone's half-angle for the cell geometry
    dirs = np.array([[math.cos(u - gtheta), math.sin(u - gtheta)],
                     [math.cos(u + gtheta), math.sin(u + gtheta)]]) * sign
    if degenerate:
        dirs = dirs[:1]
    A, B, N = _edge_arrays(world)
    edges = world.edges
    m = len(edges)
    sticking_edge = np.array([mech.can_stick_on_edge(e, u, theta, alpha) for e in edges], bool)

    gpolys, glines, gpoints = split_geometry(goal)
    spolys, slines, spoints = split_geometry(start)
    spolys = [p for p in (q.intersection(free) for q in spolys) if not p.is_empty]
    spolys = split_geometry(GeometryCollection(spolys))[0] if spolys else []
    goal_lines_geom = shapely.union_all(glines) if glines else EMPTY
    goal_poly_geom = shapely.union_all(gpolys) if gpolys else EMPTY
    if not goal_lines_geom.is_empty:
        shapely.prepare(goal_lines_geom)
    if not goal_poly_geom.is_empty:
        shapely.prepare(goal_poly_geom)
    gl_hit = goal_lines_geom.buffer(10 * tol) if not goal_lines_geom.is_empty else EMPTY
    if not gl_hit.is_empty:
        shapely.prepare(gl_hit)

    # Critical points.
    crit = [v.point for v in world.vertices]
    for geom in [*gpolys, *spolys]:
        for ring in [geom.exterior, *geom.interiors]:
            crit.extend(tuple(c) for c in ring.coords[:-1])
    for geom in [*glines, *slines]:
        crit.extend(tuple(c) for c in geom.coords)
    crit.extend((p.x, p.y) for p in [*gpoints, *spoints])
    crit_arr = np.array(crit, dtype=float).reshape(-1, 2)

    ray_segs, n_rays, rounds = _cast_rays(world, free, crit_arr, dirs, mode, sticking_edge,
                                          gl_hit, u)

    linework = [free.boundary]
    if len(ray_segs):
        linework.append(shapely.multilinestrings(shapely.linestrings(ray_segs)))
    linework.extend(glines)
    linework.extend(p.boundary for p in gpolys)
    linework.extend(slines)
    linework.extend(p.boundary for p in spolys)
    noded = shapely.unary_union(linework, grid_size=g)
    noded_parts = shapely.get_parts(noded)
    if len(noded_parts) > segment_budget(m):
        raise ArrangementTooLarge(u, mode, f"has {len(noded_parts)} segments (its budget: "
                                           f"{segment_budget(m)}, {SEGMENTS_PER_EDGE} per edge "
                                           f"or at least {MIN_SEGMENT_BUDGET})")
    faces_all = np.array(shapely.get_parts(shapely.polygonize(noded_parts)))
    if len(faces_all):
        reps = shapely.point_on_surface(faces_all)
        rx, ry = shapely.get_x(reps), shapely.get_y(reps)
        inside = shapely.contains_xy(free, rx, ry)
        faces = faces_all[inside]
        rx, ry = rx[inside], ry[inside]
    else:
        faces = faces_all
        rx = ry = np.zeros(0)
    nf = len(faces)

    # Ring segments of all faces.
    rings, ring_face = shapely.get_rings(faces, return_index=True)
    coords, coord_ring = shapely.get_coordinates(rings, return_index=True)
    same = coord_ring[:-1] == coord_ring[1:]
    i0 = np.flatnonzero(same)
    p0, p1 = coords[i0], coords[i0 + 1]
    seg_ring = coord_ring[i0]
    seg_face = ring_face[seg_ring]
    is_ext = np.r_[True, ring_face[1:] != ring_face[:-1]] if len(ring_face) else np.zeros(0, bool)
    area = np.bincount(seg_ring, weights=p0[:, 0] * p1[:, 1] - p1[:, 0] * p0[:, 1],
                       minlength=len(rings))
    face_left = (area > 0) ^ ~is_ext
    dvec = p1 - p0
    lnorm = np.stack([-dvec[:, 1], dvec[:, 0]], axis=1)
    mout = np.where(face_left[seg_ring][:, None], -lnorm, lnorm)
    ang = np.arctan2(mout[:, 1], mout[:, 0])
    # Snap rounding tilts a segment by up to ~grid/length: a side along a cast ray (exactly an
    # extreme direction of K) must stay one-way, so the angular slack grows for short sides.
    seglen = np.hypot(dvec[:, 0], dvec[:, 1])
    slack = 1e-7 + 8.0 * g / np.maximum(seglen, 1e-300)
    exits = np.abs(_wrap(ang - u)) < math.pi / 2 + gtheta - slack
    enters = np.abs(_wrap(ang + math.pi - u)) < math.pi / 2 + gtheta - slack

    ik0 = np.rint(p0 / g).astype(np.int64)
    ik1 = np.rint(p1 / g).astype(np.int64)
    swap = (ik0[:, 0] > ik1[:, 0]) | ((ik0[:, 0] == ik1[:, 0]) & (ik0[:, 1] > ik1[:, 1]))
    keys = np.where(swap[:, None], np.hstack([ik1, ik0]), np.hstack([ik0, ik1]))
    nonzero = np.any(ik0 != ik1, axis=1)
    _, seg_id, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    seg_id = seg_id.ravel()
    mids = 0.5 * (p0 + p1)

    on_goal_line = np.zeros(len(i0), bool)
    if not goal_lines_geom.is_empty and len(i0):
        on_goal_line = shapely.intersects_xy(goal_lines_geom.buffer(10 * tol), mids[:, 0],
                                             mids[:, 1]) & nonzero
    start_lines_geom = shapely.union_all(slines) if slines else EMPTY
    on_start_line = np.zeros(len(i0), bool)
    if not start_lines_geom.is_empty and len(i0):
        on_start_line = shapely.intersects_xy(start_lines_geom.buffer(10 * tol), mids[:, 0],
                                              mids[:, 1]) & nonzero

    # Edge pieces: segments that only one free face has.
    boundary_occ = np.flatnonzero((counts[seg_id] == 1) & nonzero)
    edge_lines = [e.segment() for e in edges]
    tree = shapely.STRtree(edge_lines)
    bmid = shapely.points(mids[boundary_occ])
    near = tree.query_nearest(bmid, return_distance=True, all_matches=False)
    (qi, ti), dist = near
    piece_edge_occ = np.full(len(boundary_occ), -1, dtype=np.int64)
    piece_edge_occ[qi] = ti
    good = (np.asarray(dist) <= 1e3 * g)
    mask_ok = np.zeros(len(boundary_occ), bool)
    mask_ok[qi[good]] = True
    boundary_occ = boundary_occ[mask_ok]
    piece_edge = piece_edge_occ[mask_ok]
    npc = len(boundary_occ)
    nv = len(world.vertices)
    vkey = {}
    for vi, v in enumerate(world.vertices):
        vkey[(int(round(v.point[0] / g)), int(round(v.point[1] / g)))] = vi
    tracks = _find_tracks(noded, free, u, g, tree, vkey) if degenerate else _Tracks.none()
    t0 = nf + npc + nv  # first track cell
    l0 = t0 + len(tracks.lines)  # first landing cell
    sink = l0 + len(tracks.landing_edge)
    ncell = sink + 1
    succ: list[list[int]] = [[] for _ in range(ncell)]

    # face -> face across shared segments (or into the goal sink across a goal line)
    order = np.argsort(seg_id, kind="stable")
    sid_sorted = seg_id[order]
    pair_pos = np.flatnonzero((sid_sorted[:-1] == sid_sorted[1:]))
    for pp in pair_pos:
        a_, b_ = order[pp], order[pp + 1]
        if not nonzero[a_]:
            continue
        fa, fb = int(seg_face[a_]), int(seg_face[b_])
        if on_goal_line[a_]:
            if exits[a_]:
                succ[fa].append(sink)
            if exits[b_]:
                succ[fb].append(sink)
            continue
        if exits[a_]:
            succ[fa].append(fb)
        if exits[b_]:
            succ[fb].append(fa)

    # pieces
    pieces: list[tuple[int, LineString]] = []
    TA = np.array([e.a for e in edges], dtype=float).reshape(-1, 2)
    TT = np.array([e.tangent for e in edges], dtype=float).reshape(-1, 2)
    pa, pb = p0[boundary_occ], p1[boundary_occ]
    ta = np.einsum("ij,ij->i", pa - TA[piece_edge], TT[piece_edge])
    tb = np.einsum("ij,ij->i", pb - TA[piece_edge], TT[piece_edge])
    flip = ta > tb
    pa2 = np.where(flip[:, None], pb, pa)
    pb2 = np.where(flip[:, None], pa, pb)
    piece_param = 0.5 * (ta + tb)
    piece_lines = shapely.linestrings(np.stack([pa2, pb2], axis=1)) if npc else []
    pm = 0.5 * (pa2 + pb2)
    breaks = [mech.can_break_contact(e, u, theta) for e in edges]
    for k in range(npc):
        jj = int(piece_edge[k])
        occ = boundary_occ[k]
        pieces.append((jj, piece_lines[k]))
        cell = nf + k
        f = int(seg_face[occ])
        if exits[occ]:
            succ[f].append(cell)
        if breaks[jj]:
            succ[cell].append(f)

    vstart = {}  # edge -> vertex at its a end
    vend = {}
    for vi, v in enumerate(world.vertices):
        vstart[v.outgoing] = vi
        vend[v.incoming] = vi
    slide = [mech.possible_slide_directions(e, u, theta, alpha) for e in edges]
    first_piece: dict[int, int] = {}
    last_piece: dict[int, int] = {}
    if npc:
        ordp = np.lexsort((piece_param, piece_edge))
        for a_, b_ in zip(ordp[:-1], ordp[1:], strict=False):
            if piece_edge[a_] == piece_edge[b_]:
                jj = int(piece_edge[a_])
                if 1 in slide[jj]:
                    succ[nf + a_].append(nf + b_)
                if -1 in slide[jj]:
                    succ[nf + b_].append(nf + a_)
        for k in ordp:
            jj = int(piece_edge[k])
            first_piece.setdefault(jj, int(k))
            last_piece[jj] = int(k)
    for jj in range(m):
        if jj in first_piece and -1 in slide[jj] and jj in vstart:
            succ[nf + first_piece[jj]].append(nf + npc + vstart[jj])
        if jj in last_piece and 1 in slide[jj] and jj in vend:
            succ[nf + last_piece[jj]].append(nf + npc + vend[jj])
    for vi, v in enumerate(world.vertices):
        cell = nf + npc + vi
        if v.outgoing in first_piece and 1 in slide[v.outgoing]:
            succ[cell].append(nf + first_piece[v.outgoing])
        if v.incoming in last_piece and -1 in slide[v.incoming]:
            succ[cell].append(nf + last_piece[v.incoming])

    _link_tracks(tracks, succ, nf, npc, t0, l0, vkey, piece_edge, pa2, pb2, slide, g)

    # vertices <-> faces through the face's sector at the vertex
    vxs = np.array(sorted({k[0] for k in vkey}), dtype=np.int64)
    cand = np.flatnonzero(np.isin(ik0[:, 0], vxs))
    # previous segment of each segment within its ring (cyclic)
    ring_first = np.r_[0, np.flatnonzero(seg_ring[1:] != seg_ring[:-1]) + 1]
    ring_last = np.r_[ring_first[1:] - 1, len(seg_ring) - 1]
    prev = np.arange(len(seg_ring)) - 1
    prev[ring_first] = ring_last
    lo, hi = u - gtheta, u + gtheta
    for sidx in cand:
        vi = vkey.get((int(ik0[sidx, 0]), int(ik0[sidx, 1])))
        if vi is None:
            continue
        w = p0[sidx]
        q = p1[sidx]
        pprev = p0[prev[sidx]]
        a_ang = math.atan2(pprev[1] - w[1], pprev[0] - w[0])
        b_ang = math.atan2(q[1] - w[1], q[0] - w[0])
        if face_left[seg_ring[sidx]]:
            st, width = b_ang, (a_ang - b_ang) % (2 * math.pi)
        else:
            st, width = a_ang, (b_ang - a_ang) % (2 * math.pi)
        f = int(seg_face[sidx])
        cell = nf + npc + vi
        eps = 1e-7 + 8.0 * g / max(min(seglen[sidx], seglen[prev[sidx]]), 1e-300)
        if _sector_meets(st, width, lo, hi, eps):
            succ[cell].append(f)
        if _sector_meets(st, width, lo + math.pi, hi + math.pi, eps):
            succ[f].append(cell)

    # labels
    goal_mask = np.zeros(ncell, bool)
    goal_mask[sink] = True
    start_mask = np.zeros(ncell, bool)
    if not goal_poly_geom.is_empty and nf:
        goal_mask[:nf] = shapely.intersects_xy(goal_poly_geom, rx, ry)
    gl_buf = goal_lines_geom.buffer(10 * tol) if not goal_lines_geom.is_empty else EMPTY
    gp_buf = goal_poly_geom.buffer(10 * tol) if not goal_poly_geom.is_empty else EMPTY
    if npc:
        if not gl_buf.is_empty:
            goal_mask[nf:nf + npc] |= shapely.intersects_xy(gl_buf, pm[:, 0], pm[:, 1])
        if not gp_buf.is_empty:
            goal_mask[nf:nf + npc] |= shapely.intersects_xy(gp_buf, pm[:, 0], pm[:, 1])
    vp = np.array([v.point for v in world.vertices], dtype=float).reshape(-1, 2)
    if nv:
        for buf in (gl_buf, gp_buf):
            if not buf.is_empty:
                goal_mask[nf + npc:t0] |= shapely.intersects_xy(buf, vp[:, 0], vp[:, 1])
        for p in gpoints:
            goal_mask[nf + npc:t0] |= np.hypot(vp[:, 0] - p.x, vp[:, 1] - p.y) <= 10 * tol

    if spolys and nf:
        sp = shapely.union_all(spolys)
        start_mask[:nf] = shapely.intersects_xy(sp, rx, ry)
        spb = sp.buffer(10 * tol)
        if npc:
            start_mask[nf:nf + npc] |= shapely.intersects_xy(spb, pm[:, 0], pm[:, 1])
        if nv:
            start_mask[nf + npc:t0] |= shapely.intersects_xy(spb, vp[:, 0], vp[:, 1])
    if slines:
        sb_ = start_lines_geom.buffer(10 * tol)
        if npc:
            start_mask[nf:nf + npc] |= shapely.intersects_xy(sb_, pm[:, 0], pm[:, 1])
        if nv:
            start_mask[nf + npc:t0] |= shapely.intersects_xy(sb_, vp[:, 0], vp[:, 1])
        # start segments inside free space: the faces they move into
        for occ in np.flatnonzero(on_start_line & (counts[seg_id] == 2)):
            if enters[occ]:
                start_mask[int(seg_face[occ])] = True
    extra_start_points = []
    for p in spoints:
        hit = False
        if nv:
            close = np.flatnonzero(np.hypot(vp[:, 0] - p.x, vp[:, 1] - p.y) <= 10 * tol)
            for vi in close:
                start_mask[nf + npc + vi] = True
                hit = True
        if not hit:
            extra_start_points.append(p)
    if extra_start_points:
        # points off the vertices: the cells (pieces, or faces in the cone K) they start in
        for p in extra_start_points:
            _mark_point_start(p, u, gtheta, nf, pieces, faces, start_mask, p0, p1, seg_face,
                              face_left, seg_ring, g, tol)

    if len(tracks.lines):
        _label_tracks(tracks, t0, l0, goal_mask, start_mask, goal_poly_geom, gl_buf, gp_buf,
                      gpoints, (spolys, slines, spoints), tol)

    stick = np.zeros(ncell, bool)
    for k, (jj, _) in enumerate(pieces):
        stick[nf + k] = sticking_edge[jj]
    for vi, v in enumerate(world.vertices):
        stick[nf + npc + vi] = mech.can_stick_at_vertex(world, v, u, theta, alpha)
    stick[l0:sink] = sticking_edge[tracks.landing_edge]
    bad = stick & ~goal_mask

    info = {"rays": n_rays, "ray_rounds": rounds, "segments": len(noded_parts), "faces": nf,
            "pieces": npc}
    if degenerate:
        info["tracks"] = len(tracks.lines)
    return Arrangement(world, u, list(faces), pieces, nv, succ, goal_mask, start_mask, bad,
                       stick, n_rays, info, tracks.lines, tracks.landings)


# --------------------------------------------------------------------------------------------
# Tracks: the one-dimensional cells of a degenerate cone (theta = 0)
#
# With one direction the trajectory from a point in free space is a segment along u, not a
# face: the cast rays (and the rays of start points, which polygonize drops as dangles) are
# cells of their own. A track leads to the next track along the same line, to the world vertex
# or the edge point (a landing) at its end; a vertex whose free sector contains u leaves along
# its own track; a landing sticks or slides into the edge piece on its slide side.


@dataclass
class _Tracks:
    lines: list[LineString]  # oriented along u
    up: list[tuple[int, int]]  # grid keys of the upstream and downstream ends
    down: list[tuple[int, int]]
    up_xy: np.ndarray
    mid_xy: np.ndarray
    landings: list[Point]
    landing_key: list[tuple[int, int]]
    landing_edge: np.ndarray  # edge index per landing

    @staticmethod
    def none() -> _Tracks:
        z = np.zeros((0, 2))
        return _Tracks([], [], [], z, z, [], [], np.zeros(0, dtype=np.int64))


def _find_tracks(noded, free, u, g, edge_tree, vkey) -> _Tracks:
    coords, part = shapely.get_coordinates(shapely.get_parts(noded), return_index=True)
    same = np.flatnonzero(part[:-1] == part[1:])
    a, b = coords[same], coords[same + 1]
    d = b - a
    ux, uy = math.cos(u), math.sin(u)
    along = d[:, 0] * ux + d[:, 1] * uy
    across = np.abs(d[:, 0] * uy - d[:, 1] * ux)
    cand = np.flatnonzero((np.abs(along) > 2 * g) & (across <= 2 * g))
    a, b = a[cand], b[cand]
    flip = along[cand] < 0
    a, b = np.where(flip[:, None], b, a), np.where(flip[:, None], a, b)
    mid = 0.5 * (a + b)
    inside = shapely.contains_xy(free, mid[:, 0], mid[:, 1])
    inside &= shapely.distance(free.boundary, shapely.points(mid)) > 4 * g
    a, b, mid = a[inside], b[inside], mid[inside]
    up = [tuple(k) for k in np.rint(a / g).astype(np.int64).tolist()]
    down = [tuple(k) for k in np.rint(b / g).astype(np.int64).tolist()]
    ups = set(up)
    land_key, land_xy = [], []
    for k, xy in zip(down, b, strict=True):
        if k not in ups and k not in vkey and k not in land_key:
            land_key.append(k)
            land_xy.append(xy)
    landings = [Point(xy) for xy in land_xy]
    edge = np.zeros(len(landings), dtype=np.int64)
    if landings:
        (qi, ti), dist = edge_tree.query_nearest(landings, return_distance=True,
                                                 all_matches=False)
        edge[qi] = ti
        if np.any(np.asarray(dist) > 1e3 * g):  # pragma: no cover - rays end on edges
            raise RuntimeError("a track of the arrangement ends off the free-space boundary")
    lines = [LineString([p, q]) for p, q in zip(a, b, strict=True)]
    return _Tracks(lines, up, down, a, mid, landings, land_key, edge)


def _link_tracks(tr: _Tracks, succ, nf, npc, t0, l0, vkey, piece_edge, pa2, pb2, slide, g):
    if not tr.lines:
        return
    starting: dict[tuple[int, int], list[int]] = {}
    for i, k in enumerate(tr.up):
        starting.setdefault(k, []).append(t0 + i)
    landing = {k: l0 + i for i, k in enumerate(tr.landing_key)}
    for i, k in enumerate(tr.down):
        nxt = starting.get(k) or ([nf + npc + vkey[k]] if k in vkey else [landing[k]])
        succ[t0 + i].extend(nxt)
    for k, vi in vkey.items():
        succ[nf + npc + vi].extend(starting.get(k, ()))
    a_key = {(int(e), tuple(k)): nf + i for i, (e, k) in
             enumerate(zip(piece_edge, np.rint(pa2 / g).astype(np.int64).tolist(), strict=True))}
    b_key = {(int(e), tuple(k)): nf + i for i, (e, k) in
             enumerate(zip(piece_edge, np.rint(pb2 / g).astype(np.int64).tolist(), strict=True))}
    for i, (k, e) in enumerate(zip(tr.landing_key, tr.landing_edge.tolist(), strict=True)):
        if 1 in slide[e] and (e, k) in a_key:
            succ[l0 + i].append(a_key[(e, k)])
        if -1 in slide[e] and (e, k) in b_key:
            succ[l0 + i].append(b_key[(e, k)])


def _label_tracks(tr: _Tracks, t0, l0, goal_mask, start_mask, goal_poly, gl_buf, gp_buf,
                  gpoints, start_parts, tol):
    """Goal and start labels of the tracks (by their midpoints; a track also starts where its
    upstream end lies in the start set) and of the landings."""
    nt, nl = len(tr.lines), len(tr.landings)
    mx, my = tr.mid_xy[:, 0], tr.mid_xy[:, 1]
    lxy = np.array([(p.x, p.y) for p in tr.landings]).reshape(-1, 2)
    if not goal_poly.is_empty:
        goal_mask[t0:t0 + nt] |= shapely.intersects_xy(goal_poly, mx, my)
    for buf in (gl_buf, gp_buf):
        if not buf.is_empty and nl:
            goal_mask[l0:l0 + nl] |= shapely.intersects_xy(buf, lxy[:, 0], lxy[:, 1])
    for p in gpoints:
        goal_mask[l0:l0 + nl] |= np.hypot(lxy[:, 0] - p.x, lxy[:, 1] - p.y) <= 10 * tol
    spolys, slines, spoints = start_parts
    parts = [*spolys, *slines, *spoints]
    if not parts:
        return
    sbuf = shapely.union_all(parts).buffer(10 * tol)
    start_mask[t0:t0 + nt] |= shapely.intersects_xy(sbuf, mx, my)
    start_mask[t0:t0 + nt] |= shapely.intersects_xy(sbuf, tr.up_xy[:, 0], tr.up_xy[:, 1])
    if nl:
        start_mask[l0:l0 + nl] |= shapely.intersects_xy(sbuf, lxy[:, 0], lxy[:, 1])


def _mark_point_start(p, u, theta, nf, pieces, faces, start_mask, p0, p1, seg_face, face_left,
                      seg_ring, g, tol):
    """A start point that is not a world vertex: it lies on an edge piece, or is a node of the
    arrangement (its own rays start there) from which it enters the faces whose sector meets K."""
    for k, (_, pc) in enumerate(pieces):
        if pc.distance(p) <= 10 * tol:
            start_mask[nf + k] = True
    key = np.rint(np.array([p.x, p.y]) / g).astype(np.int64)
    ik0 = np.rint(p0 / g).astype(np.int64)
    at = np.flatnonzero(np.all(ik0 == key, axis=1))
    if len(at) == 0:
        if theta == 0.0:
            return  # a point inside a face moves along its own track only (a degenerate cone)
        for fi, f in enumerate(faces):
            if f.covers(p):
                start_mask[fi] = True
        return
    w = p0[at[0]]
    for sidx in at:
        # previous point of the ring
        r = seg_ring[sidx]
        ridx = np.flatnonzero(seg_ring == r)
        pos = int(np.flatnonzero(ridx == sidx)[0])
        pprev = p0[ridx[pos - 1]]
        q = p1[sidx]
        a_ang = math.atan2(pprev[1] - w[1], pprev[0] - w[0])
        b_ang = math.atan2(q[1] - w[1], q[0] - w[0])
        if face_left[r]:
            st, width = b_ang, (a_ang - b_ang) % (2 * math.pi)
        else:
            st, width = a_ang, (b_ang - a_ang) % (2 * math.pi)
        if _sector_meets(st, width, u - theta, u + theta):
            start_mask[int(seg_face[sidx])] = True
