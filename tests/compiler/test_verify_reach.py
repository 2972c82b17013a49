"""Verification of reach plans: exact checks and simulation under the three natures."""

from dataclasses import replace

import numpy as np
import pytest
from shapely.geometry import LineString, box

from mplan.compiler.solvers.preimage import ReachPlan, plan_reach
from mplan.compiler.verify.reach import VerificationFailed, verify_reach_plan
from mplan.runtime.world import World
from tests.helpers.chamfer_scene import DEG, DIRS, GOAL, START, chamfer


@pytest.fixture(scope="module")
def chamfer_plan():
    w = chamfer()
    return w, plan_reach(w, START, GOAL, directions_rad=DIRS, max_steps=3)


def test_chamfered_plan_verifies_with_1000_runs_per_step(chamfer_plan):
    w, plan = chamfer_plan
    out = verify_reach_plan(w, START, GOAL, plan, runs_per_step=1000, seed=1)
    assert isinstance(out, ReachPlan)
    v = out.verification
    assert v["exact"]["passed"] == v["exact"]["checks"] > 0
    assert v["exact"]["tolerance"] > 0
    sim = v["simulation"]
    assert sim["runs_per_step"] >= 1000
    assert set(sim["per_nature"]) == {"random", "extremes", "adversarial"}
    for step in sim["steps"]:
        assert sum(n["runs"] for n in step["natures"].values()) >= 1000
        assert all(n["runs"] == n["successes"] for n in step["natures"].values())
    assert sim["runs"] == sim["successes"] >= 2000
    assert v["planner"]["steps"] == 2


def test_a_wrong_direction_fails_the_simulation(chamfer_plan):
    w, plan = chamfer_plan
    last = plan.steps[-1]
    # keep the sets (so the exact checks pass) but command straight down: the block tops stick
    bad = replace(plan, steps=(plan.steps[0], replace(last, direction_rad=270 * DEG)))
    with pytest.raises(VerificationFailed, match="simulation failed at step 2"):
        verify_reach_plan(w, START, GOAL, bad, runs_per_step=300, seed=0)


def test_a_start_outside_the_preimage_fails_the_exact_check(chamfer_plan):
    w, plan = chamfer_plan
    first = plan.steps[0]
    bad = replace(plan, steps=(replace(first, start_set=box(0, 0, 100, 80)), *plan.steps[1:]))
    with pytest.raises(VerificationFailed, match="exact check failed"):
        verify_reach_plan(w, box(0, 0, 100, 80), GOAL, bad, runs_per_step=30)


def test_sense_plan_verifies():
    w = World((0, 0, 100, 100), (), 0.3, 5 * DEG, 0.5)
    goal = box(30, 20, 70, 40)
    start = box(45, 70, 55, 80)
    plan = plan_reach(w, start, goal, directions_rad=DIRS, max_steps=2)
    out = verify_reach_plan(w, start, goal, plan, runs_per_step=1000, seed=3)
    assert out.verification["simulation"]["successes"] >= 1000


# ---- (c) execution of the compiled program through the interpreter -------------------------

def _program(w, plan, goal):
    from mplan.runtime.program import MotionCommand, Program
    return Program("t", "reach", tuple(MotionCommand(s.direction_rad, s.termination, s.subgoal,
                                                     s.reachable) for s in plan.steps),
                   world=w, start=START, goal=goal)


def test_execution_check_runs_the_program_per_nature(chamfer_plan):
    from mplan.compiler.verify.reach import verify_execution
    w, plan = chamfer_plan
    rec = verify_execution(_program(w, plan, GOAL), runs_per_nature=2, seed=5)
    assert rec["per_nature"] == {n: {"runs": 2, "successes": 2}
                                 for n in ("random", "extremes", "adversarial")}
    assert rec["runs"] == rec["successes"] == 6


def test_a_program_the_interpreter_cannot_finish_is_rejected(chamfer_plan):
    from mplan.compiler.verify.reach import verify_execution
    w, plan = chamfer_plan
    # every step ends where it should, but the task's goal is another edge: never certain
    program = _program(w, plan, LineString([(0, 80), (100, 80)]))
    with pytest.raises(VerificationFailed, match="could not run the program: 2 of 2 .*nature "
                                                 "random.*goal was not certain"):
        verify_execution(program, runs_per_nature=2)


def test_compile_rejects_a_plan_whose_runs_fail_in_the_interpreter(tmp_path, monkeypatch):
    """Exact checks and simulation pass, but the robot's readings (here: a sensor off by ten
    times its stated error) contradict the I-state: the task must fail with E701, not be
    emitted as verified."""
    from mplan.compiler.pipeline import compile_file
    from mplan.runtime.simulator import Simulator
    from tests.helpers.scaled_scene import chamfer_text

    honest = Simulator._sense
    monkeypatch.setattr(Simulator, "_sense",
                        lambda self: tuple(np.add(honest(self), (5.0, 0.0))))
    path = tmp_path / "c.plan"
    path.write_text(chamfer_text())
    result = compile_file(str(path), runs_per_step=60)
    assert not result.ok and not result.tasks
    (d,) = [d for d in result.diagnostics if d.is_error]
    assert d.code == "E701"
    assert "the interpreter could not run the program" in d.message
    assert "InconsistentReadings" in d.message
