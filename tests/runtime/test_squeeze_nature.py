"""The simulator's nature for squeezes and pushes: angle errors within the gripper error."""

import math
import re
import subprocess
import sys

import numpy as np
import pytest

from mplan.compiler.pipeline import compile_file
from mplan.runtime.scripting import run_program
from mplan.runtime.simulator import Simulator
from mplan.runtime.squeeze_physics import orientation_deviations

PLAN = """part block {{
    polygon (0, 0) (2, 0) (2, 1) (0.25, 1.5)
}}
task orient {{
    squeeze block
    gripper error {error} deg
}}
task shove {{
    push block
    gripper error {error} deg
}}
"""


def _compiled(tmp_path, error_deg=2.0):
    path = tmp_path / "part.plan"
    path.write_text(PLAN.format(error=error_deg))
    result = compile_file(str(path), samples=500)
    assert result.ok, result.diagnostics
    return path, {t.name: t for t in result.tasks}


def _deviation(x, planned, period):
    """Independent: distance to the nearest planned orientation with math.remainder."""
    return min((math.remainder(x - p, period) for p in planned), key=abs)


def test_deviations_match_an_independent_computation():
    rng = np.random.default_rng(3)
    planned, period = [0.3, 0.3 + math.pi], math.pi
    x = rng.uniform(-10, 10, 200)
    got = orientation_deviations(x, planned, period)
    assert got == pytest.approx([_deviation(v, planned, period) for v in x], abs=1e-12)


@pytest.mark.parametrize("nature", ["random", "extremes", "adversarial"])
@pytest.mark.parametrize("task", ["orient", "shove"])
def test_errors_within_the_margin_end_in_the_planned_orientation(tmp_path, nature, task):
    _, tasks = _compiled(tmp_path)
    program = tasks[task].program
    e = math.radians(2.0)
    assert math.radians(tasks[task].document["margin_deg"]) >= e
    for seed in range(12):
        sim = Simulator(program, nature=nature, seed=seed, gripper_error=e)
        for step in program.steps:
            (sim.push if task == "shove" else sim.squeeze)(step.angle)
        errors = np.array(sim.action_errors)
        assert len(errors) == len(program.steps)
        assert np.all(np.abs(errors) <= e)
        if nature == "extremes":
            assert np.allclose(np.abs(errors), e)
        # the part ends in the planned orientation, turned by the last action's error
        dev = _deviation(sim.orientation, program.final_orientations, program.period)
        assert dev == pytest.approx(errors[-1], abs=1e-7)


def test_adversary_breaks_a_plan_beyond_its_margin(tmp_path):
    _, tasks = _compiled(tmp_path)
    program = tasks["orient"].program
    margin = math.radians(tasks["orient"].document["margin_deg"])
    summary = run_program(program, runs=30, nature="adversarial", gripper_error=1.3 * margin)
    dev = orientation_deviations(summary.final_orientations, program.final_orientations,
                                 program.period)
    assert np.any(np.abs(dev) > 1.3 * margin + 1e-9)  # some runs end in another orientation
    inside = run_program(program, runs=30, nature="adversarial", gripper_error=0.99 * margin)
    dev = orientation_deviations(inside.final_orientations, program.final_orientations,
                                 program.period)
    assert np.all(np.abs(dev) <= 0.99 * margin + 1e-9)


def test_no_gripper_error_means_exact_actions(tmp_path):
    _, tasks = _compiled(tmp_path)
    sim = Simulator(tasks["orient"].program, nature="adversarial", seed=1)
    for step in tasks["orient"].program.steps:
        sim.squeeze(step.angle)
    assert sim.action_errors == [0.0] * len(tasks["orient"].program.steps)


def test_mplan_run_prints_spread_and_worst_deviation(tmp_path):
    path, tasks = _compiled(tmp_path)
    out = subprocess.run([sys.executable, "-m", "mplan.compiler.cli", "run", str(path),
                          "--task", "orient", "--runs", "8", "--nature", "random", "--seed", "5"],
                         capture_output=True, text=True, check=True).stdout
    line = next(s for s in out.splitlines() if s.startswith("orient (squeeze)"))
    assert "+-2 deg (the task's gripper error, random)" in line
    spread = float(re.search(r"spread ([0-9.e+-]+) deg", line).group(1))
    worst = float(re.search(r"\) ([0-9.e+-]+) deg$", line).group(1))
    # the same runs, recomputed independently
    program = tasks["orient"].program
    summary = run_program(program, runs=8, nature="random", seed=5,
                          gripper_error=math.radians(2.0))
    dev = [_deviation(x, program.final_orientations, program.period)
           for x in summary.final_orientations]
    assert spread == pytest.approx(math.degrees(max(dev) - min(dev)), rel=1e-3)
    assert worst == pytest.approx(math.degrees(max(map(abs, dev))), rel=1e-3)
    assert 0 < worst <= 2.0


def test_mplan_run_reach_prints_step_durations():
    import pathlib

    ex = pathlib.Path(__file__).parents[2] / "examples" / "chamfered_hole.plan"
    out = subprocess.run([sys.executable, "-m", "mplan.compiler.cli", "run", str(ex),
                          "--runs", "2"], capture_output=True, text=True).stdout
    line = next(s for s in out.splitlines() if "(reach)" in s)
    durations = [float(v) for v in re.search(r"durations \[([^]]*)\]", line).group(1).split(",")]
    cumulative = [float(v) for v in re.search(r"cumulative \[([^]]*)\]", line).group(1).split(",")]
    assert np.allclose(np.cumsum(durations), cumulative, atol=0.02)
    assert all(d > 0 for d in durations)
