"""Random points of a region: the start points of the verifier's runs, of the simulated robot
and of the rendered trajectories (one sampler for all three).

Uniform by area in the region's polygons; a region without area is sampled by length along
its lines, one without length among its points.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

#: Candidate batches of the rejection sampling before the rest is filled with the region's
#: representative point (a region of almost no area in a large bounding box).
MAX_BATCHES = 1000

_MULTI = (4, 5, 6, 7)  # shapely type ids of multi-part geometries and collections
_LINES = (1, 2)  # LineString, LinearRing
_POLYGON, _POINT = 3, 0


def _parts(geom: BaseGeometry) -> np.ndarray:
    """The non-empty single-part geometries of `geom`, in order."""
    parts = np.array([geom], dtype=object)
    while np.isin(shapely.get_type_id(parts), _MULTI).any():
        parts = shapely.get_parts(parts)
    return parts[~shapely.is_empty(parts)]


def _candidates(rng: np.random.Generator, bounds, m: int, layout: str) -> np.ndarray:
    x0, y0, x1, y1 = bounds
    if layout == "axes":  # m abscissae, then m ordinates
        return np.column_stack([rng.uniform(x0, x1, m), rng.uniform(y0, y1, m)])
    return rng.uniform((x0, y0), (x1, y1), size=(m, 2))  # m (x, y) pairs


def _in_area(polys, n: int, rng, layout: str, batch: int) -> np.ndarray:
    region = shapely.union_all(polys)
    shapely.prepare(region)
    found: list[np.ndarray] = []
    count = 0
    for _ in range(MAX_BATCHES):
        cand = _candidates(rng, region.bounds, batch, layout)
        cand = cand[shapely.intersects_xy(region, cand[:, 0], cand[:, 1])]
        found.append(cand)
        count += len(cand)
        if count >= n:
            return np.concatenate(found)[:n]
    c = region.representative_point()
    return np.concatenate([*found, np.repeat([[c.x, c.y]], n - count, axis=0)])


def _along_lines(lines, n: int, rng) -> np.ndarray:
    segs = []
    for ln in lines:
        c = shapely.get_coordinates(ln)
        segs.extend(zip(c[:-1], c[1:], strict=False))
    a = np.array([s[0] for s in segs])
    b = np.array([s[1] for s in segs])
    w = np.hypot(*(b - a).T)
    if w.sum() > 0:
        k = rng.choice(len(segs), size=n, p=w / w.sum())
        t = rng.uniform(0, 1, size=n)[:, None]
        return a[k] + t * (b[k] - a[k])
    return a[rng.integers(0, len(a), n)]


def sample_points(geom: BaseGeometry, n: int, rng: np.random.Generator, *, layout: str = "pairs",
                  batch: int | None = None) -> np.ndarray:
    """n random points (an (n, 2) array) of a geometry: uniform in its polygons, else along its
    lines by length, else uniformly among its points; (0, 2) for an empty geometry.

    Points in polygons are drawn by rejection from the bounding box, `batch` candidates at a
    time (default max(4n, 64)). `layout` is how a batch is drawn from `rng`: "pairs" (x, y
    interleaved; the verifier's) or "axes" (all abscissae, then all ordinates; the simulated
    robot's and the renderer's). Both are kept so that every seed still gives the points it
    gave before the three samplers were one."""
    if layout not in ("pairs", "axes"):
        raise ValueError(f"unknown layout {layout!r}")
    parts = _parts(geom)
    kinds = shapely.get_type_id(parts)
    if (kinds == _POLYGON).any():
        return _in_area(list(parts[kinds == _POLYGON]), n, rng, layout,
                        max(4 * n, 64) if batch is None else batch)
    if np.isin(kinds, _LINES).any():
        return _along_lines(list(parts[np.isin(kinds, _LINES)]), n, rng)
    if len(parts):
        arr = shapely.get_coordinates(parts)
        return arr[rng.integers(0, len(arr), n)]
    return np.zeros((0, 2))


__all__ = ["MAX_BATCHES", "sample_points"]
