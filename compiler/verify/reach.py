"""Verification of reach plans: exact set containments plus compliant-motion simulation.

(a) Exact: the task start lies in the first step's start set; every step's start set lies in its
preimage (strong backprojection), its terminal set in its subgoal and in the next step's start
set, the last terminal set in the goal. Containment is `A within B.buffer(tol)` with
tol = max(1e3 x snap grid, 10 x world.tolerance) (the arrangement's snap rounding).

(b) Simulation: `runs_per_step` executions per step (split evenly over the natures "random",
"extremes" and "adversarial", at least one each) from random points of the step's start set,
with the simulator of `mplan.runtime.compliant`. A `stick` run succeeds when it comes to rest
inside the subgoal (the command's termination fires only when the robot stops; the planner
rejects stick steps on which nature could keep the robot sliding to and fro for ever); a
`sense` run when it touches the trigger set (goal points whose 2-epsilon disc meets the
forward projection only inside the goal; `preimage.sense_trigger`), which is where the I-state
termination fires, and stops inside the goal.

A plan that fails any check raises `VerificationFailed`; otherwise the plan is returned with
`verification` filled in.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from mplan.runtime import compliant
from mplan.runtime.compliant import NATURES
from mplan.runtime.world import World

from ..solvers.backprojection import grid_size, split_geometry
from ..solvers.preimage import ReachPlan, sense_trigger

__all__ = ["VerificationFailed", "verify_reach_plan", "sample_points"]


class VerificationFailed(Exception):
    pass


def sample_points(geom: BaseGeometry, n: int, rng: np.random.Generator) -> np.ndarray:
    """n random points of a geometry: area-weighted in polygons, else length-weighted on lines,
    else uniformly among its points."""
    polys, lines, pts = split_geometry(geom)
    if polys:
        region = shapely.union_all(polys)
        shapely.prepare(region)
        x0, y0, x1, y1 = region.bounds
        out = np.zeros((0, 2))
        while len(out) < n:
            cand = rng.uniform((x0, y0), (x1, y1), size=(max(4 * n, 64), 2))
            cand = cand[shapely.contains_xy(region, cand[:, 0], cand[:, 1])]
            out = np.vstack([out, cand])
        return out[:n]
    if lines:
        segs = []
        for ln in lines:
            c = np.asarray(ln.coords)
            segs.extend(zip(c[:-1], c[1:], strict=False))
        a = np.array([s[0] for s in segs])
        b = np.array([s[1] for s in segs])
        w = np.hypot(*(b - a).T)
        if w.sum() > 0:
            k = rng.choice(len(segs), size=n, p=w / w.sum())
            t = rng.uniform(0, 1, size=n)[:, None]
            return a[k] + t * (b[k] - a[k])
        return a[rng.integers(0, len(a), n)]
    if pts:
        arr = np.array([(p.x, p.y) for p in pts])
        return arr[rng.integers(0, len(arr), n)]
    return np.zeros((0, 2))


def _within(a: BaseGeometry, b: BaseGeometry, tol: float) -> bool:
    if a.is_empty:
        return True
    if b.is_empty:
        return False
    return b.buffer(tol).covers(a)


def verify_reach_plan(world: World, start: BaseGeometry, goal: BaseGeometry, plan: ReachPlan,
                      *, runs_per_step: int = 1000, seed: int = 0) -> ReachPlan:
    tol = max(1e3 * grid_size(world), 10 * world.tolerance)
    steps = plan.steps
    if not steps:
        raise VerificationFailed("the plan has no steps")
    checks: list[dict] = []

    def check(name: str, ok: bool, step: int | None):
        checks.append({"check": name, "step": step, "ok": bool(ok)})
        if not ok:
            where = f" (step {step + 1})" if step is not None else ""
            raise VerificationFailed(f"exact check failed{where}: {name}")

    check("task start inside the first start set", _within(start, steps[0].start_set, tol), None)
    for i, s in enumerate(steps):
        check("start set inside the preimage", _within(s.start_set, s.preimage, tol), i)
        check("terminal set inside the subgoal", _within(s.terminal_set, s.subgoal, tol), i)
        check("terminal set inside the reachable set", _within(s.terminal_set, s.reachable, tol), i)
        if i + 1 < len(steps):
            check("terminal set inside the next start set",
                  _within(s.terminal_set, steps[i + 1].start_set, tol), i)
    check("last subgoal inside the goal", _within(steps[-1].subgoal, goal, tol), len(steps) - 1)
    check("last terminal set inside the goal", _within(steps[-1].terminal_set, goal, tol),
          len(steps) - 1)

    # (b) simulation
    rng = np.random.default_rng(seed)
    per = max(1, math.ceil(max(runs_per_step, 1) / len(NATURES)))
    sim_tol = max(1e-6 * world.size, 100 * world.tolerance)
    sim_steps = []
    totals = {n: {"runs": 0, "successes": 0} for n in NATURES}
    for i, s in enumerate(steps):
        step_rec = {"step": i + 1, "direction_deg": round(math.degrees(s.direction_rad), 9),
                    "termination": s.termination, "natures": {}}
        if s.termination == "sense":
            polys, _, _ = split_geometry(s.subgoal)
            trigger = sense_trigger(world, shapely.union_all(polys), s.reachable)
            if trigger.is_empty:
                raise VerificationFailed(f"step {i + 1}: the sense trigger set is empty")
            target = s.subgoal.buffer(sim_tol)
        else:
            trigger = None
            target = s.subgoal.buffer(sim_tol)
        shapely.prepare(target)
        for nature in NATURES:
            starts = sample_points(s.start_set, per, rng)
            if len(starts) == 0:
                raise VerificationFailed(f"step {i + 1}: empty start set")
            res = compliant.simulate(world, starts, s.direction_rad, nature=nature, rng=rng,
                                     stop=trigger)
            inside = shapely.intersects_xy(target, res.final_positions[:, 0],
                                           res.final_positions[:, 1])
            if s.termination == "sense":
                ok = np.asarray(res.touched, bool) & inside
            else:
                # Stopped inside the subgoal: a stick command ends only when the robot stops
                # (the planner rejects steps on which nature could keep it sliding for ever).
                ok = inside & np.asarray(res.stuck, bool)
            n_ok = int(ok.sum())
            step_rec["natures"][nature] = {"runs": len(starts), "successes": n_ok,
                                           "ended_stuck": int(np.sum(ok & res.stuck))}
            step_rec["longest_time"] = max(step_rec.get("longest_time", 0.0), float(np.max(res.times)))
            totals[nature]["runs"] += len(starts)
            totals[nature]["successes"] += n_ok
            if n_ok != len(starts):
                bad = starts[~ok][0]
                fin = res.final_positions[~ok][0]
                raise VerificationFailed(
                    f"simulation failed at step {i + 1} (direction "
                    f"{math.degrees(s.direction_rad):g} deg, {s.termination}, nature {nature}): "
                    f"{len(starts) - n_ok} of {len(starts)} runs did not end in the subgoal, e.g. "
                    f"from ({bad[0]:g}, {bad[1]:g}) it ended at ({fin[0]:g}, {fin[1]:g})")
        sim_steps.append(step_rec)

    verification = dict(plan.verification)
    verification.update({
        "exact": {"tolerance": tol, "method": "within(buffer(tolerance))",
                  "checks": len(checks), "passed": sum(c["ok"] for c in checks)},
        "simulation": {"simulator": "mplan.runtime.compliant.simulate",
                       "runs_per_step": per * len(NATURES), "per_nature": totals,
                       "steps": sim_steps,
                       "runs": sum(t["runs"] for t in totals.values()),
                       "successes": sum(t["successes"] for t in totals.values())},
    })
    return replace(plan, verification=verification)
