"""Benchmark: strong backprojections for scenes of ~10, 100 and 1,000 obstacle edges, and
planning the chamfered hole.

    /tmp/venv/bin/python benchmarks/bench_backprojection.py [--repeats 5]

Scenes: random disjoint triangles in a 100 x 100 box (3 edges each), goal the middle fifth of
the floor, command straight down, theta = 5 deg, mu = 0.2. Prints median times and the fitted
exponent of time ~ edges^k.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np
from shapely.geometry import LineString, Polygon, box

from mplan.compiler.solvers.backprojection import strong_backprojection
from mplan.compiler.solvers.preimage import plan_reach
from mplan.runtime.world import World

DEG = math.pi / 180


def random_triangles(n_tri: int, seed: int = 0, size: float = 100.0):
    rng = np.random.default_rng(seed)
    placed: list[Polygon] = []
    r = 0.35 * size / math.sqrt(max(n_tri, 1))
    tries = 0
    while len(placed) < n_tri and tries < 200 * n_tri:
        tries += 1
        c = rng.uniform(0.1 * size, 0.95 * size, 2)
        ang = np.sort(rng.uniform(0, 2 * math.pi, 3))
        pts = [(c[0] + r * math.cos(a), c[1] + r * math.sin(a)) for a in ang]
        tri = Polygon(pts)
        if tri.area < 0.05 * r * r:
            continue
        if any(tri.buffer(0.02 * r).intersects(p) for p in placed):
            continue
        if not box(0.01 * size, 0.05 * size, 0.99 * size, 0.99 * size).contains(tri):
            continue
        placed.append(tri)
    return tuple((f"t{i}", tuple(p.exterior.coords)[:-1]) for i, p in enumerate(placed))


def bench_sb(n_edges: int, repeats: int):
    obs = random_triangles(max(1, n_edges // 3), seed=n_edges)
    w = World((0, 0, 100, 100), obs, 0.2, 5 * DEG, 0.5)
    goal = LineString([(40, 0), (60, 0)])
    edges = len(w.edges)
    times = []
    sb = None
    for _ in range(repeats):
        t = time.perf_counter()
        sb = strong_backprojection(w, goal, -math.pi / 2)
        times.append(time.perf_counter() - t)
    return edges, statistics.median(times), sb


def bench_chamfer(repeats: int):
    obs = (("left", ((0, 0), (44, 0), (44, 20), (40, 30), (0, 30))),
           ("right", ((56, 0), (100, 0), (100, 30), (60, 30), (56, 20))),
           ("floor", ((44, 0), (56, 0), (56, 5), (44, 5))))
    w = World((0, 0, 100, 80), obs, 0.1, 8 * DEG, 0.5)
    dirs = [2 * math.pi * k / 24 for k in range(24)]
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        plan = plan_reach(w, box(30, 42, 70, 50), LineString([(44, 5), (56, 5)]),
                          directions_rad=dirs, max_steps=3)
        times.append(time.perf_counter() - t)
    return statistics.median(times), plan


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    rows = []
    for n in (10, 100, 1000):
        edges, med, sb = bench_sb(n, args.repeats)
        rows.append((edges, med))
        print(f"SB  {edges:5d} free-space edges (target {n:4d} obstacle edges): median "
              f"{med * 1e3:8.1f} ms   rays {sb.info['rays']:6d}  faces {sb.info['faces']:6d}  "
              f"SB area {sb.region.area:9.2f}")
    x = np.log([r[0] for r in rows])
    y = np.log([r[1] for r in rows])
    k = np.polyfit(x, y, 1)[0]
    print(f"fitted scaling exponent: time ~ edges^{k:.2f}")
    print(f"1,000-edge goal (< 1 s): {'met' if rows[-1][1] < 1.0 else 'NOT met'} "
          f"({rows[-1][1]:.3f} s)")
    med, plan = bench_chamfer(args.repeats)
    dirs = ", ".join(f"{math.degrees(s.direction_rad):g} deg {s.termination}" for s in plan.steps)
    print(f"plan chamfered hole: median {med * 1e3:.1f} ms ({dirs}); goal < 5 s: "
          f"{'met' if med < 5 else 'NOT met'}")


if __name__ == "__main__":
    main()
