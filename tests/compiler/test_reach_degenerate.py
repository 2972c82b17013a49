"""Reach tasks at the edges of the planner's cases: a start inside the goal (a plan of no
motion), a perfect sensor with sense termination, and a step whose robot slides slowly."""

from __future__ import annotations

import math
import subprocess
import sys

import pytest
from shapely.geometry import box

from mplan.compiler.cli import main
from mplan.compiler.pipeline import compile_file
from mplan.compiler.verify.reach import slowest_speed
from mplan.runtime import Program
from mplan.runtime.scripting import run_program
from mplan.runtime.simulator import Simulator
from tests.helpers.scaled_scene import chamfer_text

NATURES = ("random", "extremes", "adversarial")


def _compile(tmp_path, text, runs_per_step=120):
    path = tmp_path / "t.plan"
    path.write_text(text)
    result = compile_file(str(path), runs_per_step=runs_per_step)
    assert result.ok, [d.message for d in result.diagnostics]
    (task,) = result.tasks
    return task


def _all_runs_certain(program, runs=5):
    shipped = Program.from_literal(program.to_literal())
    for nature in NATURES:
        summary = run_program(shipped, runs=runs, nature=nature, seed=3)
        assert summary.successes == summary.runs == runs, summary.errors[:1]


@pytest.mark.parametrize("termination", ["auto", "stick", "sense"])
@pytest.mark.parametrize("goal", ["goal region box (45, 6) (55, 10)",
                                  "goal region box (44, 5) (56, 20)"])
def test_a_start_inside_the_goal_is_a_plan_of_no_motion(tmp_path, termination, goal):
    task = _compile(tmp_path, chamfer_text(start=((45, 6), (55, 10)), goal=goal,
                                           termination=termination))
    assert task.program.steps == () and task.document["steps"] == []
    v = task.document["verification"]
    assert v["exact"]["checks"] == v["exact"]["passed"] == 1
    assert v["execution"]["runs"] == v["execution"]["successes"] == 9
    _all_runs_certain(task.program)
    # the robot is never moved: the start position is where the run ends
    sim = Simulator(task.program, seed=1)
    p0 = sim.position
    from mplan.runtime.interpreter import execute
    result = execute(task.program, sim)
    assert result.goal_certain and result.steps == [] and sim.position == p0
    assert box(45, 6, 55, 10).covers(result.final_istate)


def test_the_zero_step_script_exits_0(tmp_path):
    src = tmp_path / "inside.plan"
    src.write_text(chamfer_text(start=((45, 6), (55, 10)), goal="goal region box (45, 6) (55, 10)"))
    assert main(["compile", str(src), "-o", str(tmp_path / "b")]) == 0
    proc = subprocess.run([sys.executable, str(tmp_path / "b" / "insert.py"), "--runs", "3",
                           "--nature", "adversarial"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "0 step(s)" in proc.stdout and "3/3 runs ended with the goal certain" in proc.stdout


def test_a_start_partly_outside_the_goal_still_moves(tmp_path):
    task = _compile(tmp_path, chamfer_text(start=((45, 6), (55, 12)),
                                           goal="goal region box (44, 5) (56, 10)"))
    assert len(task.program.steps) >= 1


@pytest.mark.slow
@pytest.mark.parametrize("goal", ["goal region box (44, 5) (56, 20)",
                                  "goal region box (45, 6) (55, 10)"])
def test_a_perfect_sensor_with_sense_termination_plans_and_runs(tmp_path, goal):
    task = _compile(tmp_path, chamfer_text(sensing=0.0, termination="sense", goal=goal))
    steps = task.document["steps"]
    assert steps[-1]["termination"] == {"type": "sense", "sensing_error": 0.0}
    _all_runs_certain(task.program)


@pytest.mark.slow
def test_slow_sliding_is_simulated_to_its_end(tmp_path):
    """From the top right corner, 255 deg slides the robot along the top of 'right' at
    sin(7 deg) - 0.1 cos(7 deg) = 0.0226 of its speed: it needs about 1500 time units, more than
    ten diagonals (1281). The verifier must wait that long, not call the plan wrong."""
    task = _compile(tmp_path, chamfer_text(start=((99, 79), (100, 80)),
                                           goal="goal region box (45, 6) (55, 10)"), 60)
    step = task.program.steps[-1]
    assert math.degrees(step.direction) == pytest.approx(255)
    world = task.program.world
    slow = math.sin(math.radians(7)) - 0.1 * math.cos(math.radians(7))
    assert slowest_speed(world, step.direction, step.reachable) == pytest.approx(slow, rel=1e-9)
    limit = task.document["verification"]["simulation"]["steps"][-1]["time_limit"]
    assert limit == pytest.approx(10 * world.size / slow, rel=1e-9)
    _all_runs_certain(task.program, runs=2)
