"""Reach plans at extreme coordinates: far from the origin and at tiny or huge scales, the
chamfered hole gets the same verified plan, and every run of it succeeds (in-process through
the interpreter and through the generated script)."""

from __future__ import annotations

import math
import subprocess
import sys

import pytest

from mplan.compiler.cli import main
from mplan.compiler.pipeline import compile_file
from mplan.runtime import Program
from mplan.runtime.scripting import run_program
from mplan.runtime.world import World, frame_origin
from tests.helpers.scaled_scene import chamfer_text


def _compile(tmp_path, text, runs_per_step=150):
    path = tmp_path / "scaled.plan"
    path.write_text(text)
    return compile_file(str(path), runs_per_step=runs_per_step)


def _plan_of(result):
    assert result.ok, [d.message for d in result.diagnostics]
    (task,) = result.tasks
    return task


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    return _plan_of(_compile(tmp_path_factory.mktemp("ref"), chamfer_text()))


CASES = [(1.0, 1e6), (1.0, 1e9), (1e-9, 0.0), (1e-6, 0.0), (1e6, 0.0), (1e-9, 1e-3), (1e-13, 0.0),
         (1e9, 0.0)]


@pytest.mark.slow
@pytest.mark.parametrize(("scale", "offset"), CASES)
def test_scaled_chamfer_gets_the_same_plan_and_every_run_succeeds(tmp_path, reference, scale, offset):
    task = _plan_of(_compile(tmp_path, chamfer_text(scale, offset)))
    ref = reference.document["steps"]
    steps = task.document["steps"]
    assert [s["direction_deg"] for s in steps] == [s["direction_deg"] for s in ref]
    assert [s["termination"]["type"] for s in steps] == [s["termination"]["type"] for s in ref]
    # the plan document is in the file's coordinates: its goal is the file's goal edge
    (a, b) = task.document["goal"]["coordinates"]
    assert a == pytest.approx((44 * scale + offset, 5 * scale + offset), rel=1e-15, abs=1e-15)
    assert b == pytest.approx((56 * scale + offset, 5 * scale + offset), rel=1e-15, abs=1e-15)
    execution = task.document["verification"]["execution"]
    assert execution["runs"] == execution["successes"] > 0
    program = Program.from_literal(task.program.to_literal())
    for nature in ("random", "extremes", "adversarial"):
        summary = run_program(program, runs=8, nature=nature, seed=100)
        assert summary.successes == summary.runs == 8, summary.errors[:1]


def test_far_scene_is_planned_in_a_local_frame_and_reports_world_coordinates(tmp_path):
    task = _plan_of(_compile(tmp_path, chamfer_text(1.0, 1e9)))
    world = task.program.world
    # the origin is a multiple of 128 (the power of two above the size 128.06) near the centre
    assert world.origin == (1e9 + 128 * round(50 / 128), 1e9 + 128 * round(40 / 128))
    assert world.origin[0] % 128 == 0 and world.origin[1] % 128 == 0
    # exact translation: the local obstacles plus the origin are the file's coordinates
    left = dict(world.obstacles)["left"]
    assert [(x + world.origin[0], y + world.origin[1]) for x, y in left] == \
        [(1e9 + x, 1e9 + y) for x, y in ((0, 0), (44, 0), (44, 20), (40, 30), (0, 30))]
    # the tolerance is 16 float steps at 1e9, not 1e-9 of the size (which is one step there)
    assert world.tolerance == 16 * math.ulp(1e9 + 100)
    # readings come in world coordinates
    from mplan.runtime.simulator import Simulator
    sim = Simulator(task.program, seed=0)
    r = sim.move(3 * math.pi / 2, 1.0)
    assert r.position[0] > 1e9 - 1 and r.position[1] > 1e9 - 1


def test_frame_origin_is_zero_near_the_origin_and_exact_far_from_it():
    assert frame_origin((0, 0, 100, 80)) == (0.0, 0.0)
    assert frame_origin((1000, 1000, 1100, 1080)) == (0.0, 0.0)
    ox, oy = frame_origin((1e9, 1e9, 1e9 + 100, 1e9 + 80))
    for x in (1e9, 1e9 + 44, 1e9 + 100, 1e9 + 0.1):
        assert (x - ox) + ox == x
    w = World((1e9, 1e9, 1e9 + 100, 1e9 + 80), (("o", ((1e9, 1e9), (1e9 + 44, 1e9), (1e9, 1e9 + 30))),))
    loc = w.localized()
    assert loc.localized() is loc
    assert loc.free_space.area == pytest.approx(w.free_space.area, rel=1e-12)
    assert loc.to_world(loc.free_space).equals_exact(w.free_space, 1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("offset", [1e9])
def test_generated_script_runs_far_from_the_origin(tmp_path, offset):
    src = tmp_path / "far.plan"
    src.write_text(chamfer_text(1.0, offset))
    out = tmp_path / "build"
    assert main(["compile", str(src), "-o", str(out)]) == 0
    for seed, nature in ((0, "random"), (7, "extremes"), (11, "adversarial")):
        proc = subprocess.run([sys.executable, str(out / "insert.py"), "--runs", "3",
                               "--nature", nature, "--seed", str(seed)],
                              capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        assert "3/3 runs ended with the goal certain" in proc.stdout


@pytest.mark.parametrize("offset", [0.0, 1e9])
def test_no_plan_reasons_name_points_in_file_coordinates(tmp_path, offset):
    text = chamfer_text(1.0, offset).replace("directions 24", "directions 300 deg")
    result = _compile(tmp_path, text.replace("max steps 3", "max steps 1"))
    (d,) = [d for d in result.diagnostics if d.is_error]
    assert d.code == "E700"
    assert f"the corner ({100 + offset:.15g}, {30 + offset:.15g}) (right / the bounds)" in d.message


def test_backproject_far_from_the_origin_is_the_translated_backprojection(tmp_path, capsys):
    import shapely
    from shapely.affinity import translate

    polys = []
    for offset in (0.0, 1e9):
        src = tmp_path / f"bp{offset:g}.plan"
        src.write_text(chamfer_text(1.0, offset))
        assert main(["backproject", str(src), "--task", "insert", "--direction", "270"]) == 0
        polys.append(shapely.from_wkt(capsys.readouterr().out))
    near, far = polys
    moved = translate(far, -1e9, -1e9)
    assert moved.symmetric_difference(near).area < 1e-4 * near.area
    # mirror-symmetric scene under a vertical command: symmetric about x = 50
    xs = [x - 1e9 for x, _ in far.exterior.coords]
    assert max(xs) - 50 == pytest.approx(50 - min(xs), abs=1e-5)
