"""A push task whose declared centre of mass is far from the area centroid: the planner, the
verifier, the interpreter's I-state, the simulator and the generated script all push about the
same centre, and the program carries the gripper error its plan tolerates."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from mplan.compiler.pipeline import compile_file
from mplan.runtime.program import Program
from mplan.runtime.scripting import run_program
from mplan.runtime.squeeze_physics import polygon_centroid, simulate_push_many

OFF_CENTRE = """\
part bracket {
    polygon (0,0) (40,0) (40,10) (10,10) (10,30) (0,30)
    center (30, 3)
}
task push_bracket {
    push bracket
    gripper error 0.5 deg
}
"""
VERTICES = [(0, 0), (40, 0), (40, 10), (10, 10), (10, 30), (0, 30)]


@pytest.fixture(scope="module")
def compiled(tmp_path_factory):
    f = tmp_path_factory.mktemp("push") / "pc.plan"
    f.write_text(OFF_CENTRE)
    result = compile_file(str(f), samples=2000, runs_per_step=100)
    assert result.ok, result.diagnostics
    (task,) = result.tasks
    return f, task


def test_the_centre_matters_for_this_part():
    # pushing about the centroid and about (30, 3) ends in different orientations
    assert tuple(polygon_centroid(VERTICES)) == pytest.approx((15.0, 10.0))
    starts = np.linspace(0, 2 * math.pi, 50, endpoint=False)
    about_centroid = simulate_push_many(VERTICES, starts, 0.0)
    about_centre = simulate_push_many(VERTICES, starts, 0.0, center=(30.0, 3.0))
    assert np.max(np.abs(about_centroid - about_centre)) > 0.1


def test_program_carries_centre_and_gripper_error(compiled):
    _, task = compiled
    p = task.program
    assert p.center == (30.0, 3.0)
    assert p.gripper_error == pytest.approx(math.radians(0.5))
    again = Program.from_literal(p.to_literal())
    assert again.center == p.center and again.gripper_error == p.gripper_error


@pytest.mark.parametrize("nature", ["random", "extremes", "adversarial"])
def test_runs_reach_the_planned_orientation_under_every_nature(compiled, nature):
    _, task = compiled
    summary = run_program(task.program, runs=30, nature=nature, seed=3)
    assert summary.successes == 30, summary.errors
    # the simulator's true final orientations are the planned ones (mod 2 pi), within the
    # gripper error's effect
    finals = np.array(summary.final_orientations)
    planned = np.array(task.program.final_orientations)
    d = np.abs((finals[:, None] - planned[None, :] + math.pi) % (2 * math.pi) - math.pi).min(axis=1)
    assert d.max() < math.radians(1.0)


def test_generated_script_pushes_about_the_centre(compiled, tmp_path):
    f, _ = compiled
    out = tmp_path / "build"
    r = subprocess.run([sys.executable, "-m", "mplan.compiler.cli", "compile", str(f), "-o",
                        str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([sys.executable, str(out / "push_bracket.py"), "--runs", "20",
                        "--nature", "adversarial"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
