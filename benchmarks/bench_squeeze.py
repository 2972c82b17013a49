"""Benchmark: squeeze planning time vs number of hull vertices.

Usage: python benchmarks/bench_squeeze.py [--runs 5] [--verify-samples 10000] [--no-verify]

Parts are random convex polygons: points on an ellipse at random angles, radially
perturbed by a little (they stay in convex position), so the hull has every
point as a vertex.  Prints the median plan time (verification excluded) and,
separately, the verification time, and the fitted scaling exponent of the plan
time (least squares on log t vs log n).
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

from mplan.compiler.solvers.squeeze import convex_hull, plan_squeeze, squeeze_function
from mplan.compiler.verify.squeeze import verify_squeeze_plan


def ellipse_polygon(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    ang = np.sort(rng.uniform(0.0, 2 * math.pi, n))
    # a radial wiggle much smaller than the curvature keeps the points convex
    r = 1.0 + rng.uniform(-1.0, 1.0, n) * 0.1 / (n * n)
    return np.c_[2.0 * r * np.cos(ang), r * np.sin(ang)]


def circle_polygon(n: int, seed: int) -> np.ndarray:
    """Harder family: random points on a circle have many stable orientations."""
    rng = np.random.default_rng(seed)
    ang = np.sort(rng.uniform(0.0, 2 * math.pi, n))
    return np.c_[np.cos(ang), np.sin(ang)]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--verify-samples", type=int, default=10000)
    ap.add_argument("--no-verify", action="store_true")
    args = ap.parse_args()

    sizes = [10, 100, 1000, 10000]
    medians = []
    print(f"{'n':>7} {'hull':>7} {'steps':>5} {'margin deg':>10} {'plan ms (median)':>17} {'verify ms':>10}")
    for n in sizes:
        times, hull_n, plan = [], 0, None
        for run in range(args.runs):
            part = ellipse_polygon(n, seed=run)
            t0 = time.perf_counter()
            plan = plan_squeeze(part)
            times.append(time.perf_counter() - t0)
            hull_n = len(convex_hull(part))
        med = statistics.median(times)
        medians.append(med)
        vt = float("nan")
        if not args.no_verify:
            t0 = time.perf_counter()
            verify_squeeze_plan(part, plan, samples=args.verify_samples)
            vt = time.perf_counter() - t0
        print(
            f"{n:>7} {hull_n:>7} {len(plan.steps):>5} {math.degrees(plan.margin_rad):>10.4f} "
            f"{med * 1e3:>17.2f} {vt * 1e3:>10.1f}"
        )
    slope = np.polyfit(np.log(sizes[1:]), np.log(medians[1:]), 1)[0]
    print(f"fitted scaling exponent (n >= 100): {slope:.2f}")
    goals = {1000: 0.05, 10000: 2.0}
    for n, med in zip(sizes, medians, strict=True):
        if n in goals:
            ok = "ok" if med < goals[n] else "MISSED"
            print(f"goal n={n}: < {goals[n] * 1e3:.0f} ms -> {med * 1e3:.1f} ms {ok}")
    print("\nharder family (points on a circle: many stable orientations, long plans)")
    print(f"{'n':>7} {'stable':>7} {'steps':>5} {'plan ms (median)':>17}")
    for n in (10, 100, 1000):
        times = []
        for run in range(args.runs):
            part = circle_polygon(n, seed=run)
            t0 = time.perf_counter()
            plan = plan_squeeze(part)
            times.append(time.perf_counter() - t0)
        stable = len(squeeze_function(part).breakpoints)
        print(f"{n:>7} {stable:>7} {len(plan.steps):>5} {statistics.median(times) * 1e3:>17.1f}")


if __name__ == "__main__":
    main()
