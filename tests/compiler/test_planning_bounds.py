"""Bounded work for every input lint accepts: values that make reach planning pointless or huge
are warned about by lint (W710, W711) and end planning within seconds with an E700 that names
the budget and the cause (docs/preimage.md, "Work budgets")."""

import math
import pathlib
import subprocess
import sys
import time

import pytest

from mplan.compiler.pipeline import compile_file
from mplan.compiler.solvers import preimage
from mplan.compiler.solvers.backprojection import (
    MAX_RAY_ROUNDS,
    ArrangementTooLarge,
    build_arrangement,
)
from mplan.compiler.solvers.forward import forward_projection
from mplan.compiler.solvers.preimage import (
    MAX_DIRECTIONS,
    NoPlan,
    PlanningBudgetExceeded,
    plan_reach,
)
from tests.helpers.chamfer_scene import DEG, DIRS, GOAL, START, chamfer

EXAMPLE = pathlib.Path(__file__).parents[2] / "examples" / "chamfered_hole.plan"
#: Generous for a loaded 2-core machine; these inputs took 6 s to more than 900 s before.
SECONDS = 20.0


def variant(tmp_path, old: str, new: str) -> pathlib.Path:
    text = EXAMPLE.read_text()
    assert old in text
    path = tmp_path / "v.plan"
    path.write_text(text.replace(old, new, 1))
    return path


def compiled(path):
    t = time.perf_counter()
    result = compile_file(str(path), "insert", runs_per_step=30)
    elapsed = time.perf_counter() - t
    codes = [d.code for d in result.diagnostics if d.code != "W500"]
    e700 = [d.message for d in result.diagnostics if d.code == "E700"]
    return elapsed, codes, e700[0] if e700 else ""


@pytest.mark.parametrize("degrees", ["85", "88", "89.9", "89.9999999"])
def test_control_error_near_90_deg_ends_quickly_naming_the_cause(tmp_path, degrees):
    path = variant(tmp_path, "control error 8 deg", f"control error {degrees} deg")
    elapsed, codes, msg = compiled(path)
    assert elapsed < SECONDS
    assert codes == ["W710", "E700"]
    assert "planning stopped" in msg and "budget" in msg
    assert "theta + alpha" in msg and ">= 90 deg" in msg
    assert f"control error {degrees} deg is close to 90 deg" in msg
    assert "internal" not in msg


@pytest.mark.parametrize("count", ["100000", "1000000000"])
def test_many_directions_stop_at_once(tmp_path, count):
    # a billion directions must be refused before they are built (12 s and 1.4 GB for 3e7)
    path = variant(tmp_path, "directions 24 ", f"directions {count} ")
    elapsed, codes, msg = compiled(path)
    assert elapsed < 5.0
    assert codes == ["W711", "E700"]
    assert f"{count} candidate directions" in msg and f"maximum of {MAX_DIRECTIONS}" in msg


def test_huge_friction_stops_at_the_task_budget(tmp_path):
    path = variant(tmp_path, "friction 0.1 ", "friction 1e6 ")
    elapsed, codes, msg = compiled(path)
    assert elapsed < SECONDS
    assert codes == ["W710", "E700"]
    w = chamfer(mu=1e6)
    budget = preimage.task_work_budget(w)
    assert f"work budget ({budget} arrangement segments" in msg
    assert f"theta + alpha = {math.degrees(w.control_error + w.friction_angle):.4g} deg" in msg
    # what the shorter searches found is still said
    assert "in one motion the robot can stick outside the goal" in msg


def test_the_cli_reports_a_near_90_deg_control_error_as_a_diagnostic(tmp_path):
    path = variant(tmp_path, "control error 8 deg", "control error 89.9999999 deg")
    t = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "mplan.compiler.cli", "compile", str(path),
                           "--task", "insert", "-o", str(tmp_path / "out")],
                          capture_output=True, text=True, timeout=300)
    assert time.perf_counter() - t < SECONDS + 5
    assert proc.returncode == 1, proc.stderr
    out = proc.stdout + proc.stderr
    assert "[W710]" in out and "[E700]" in out
    assert f"more than {MAX_RAY_ROUNDS} rounds of reflections" in out
    assert "internal error" not in out and "Traceback" not in out
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_one_arrangement_stops_at_its_ray_budget():
    w = chamfer(theta=89.9999999 * DEG)
    t = time.perf_counter()
    with pytest.raises(ArrangementTooLarge) as exc:
        forward_projection(w, START, 0.0)
    assert time.perf_counter() - t < 5.0
    assert "forward projection under 0 deg" in str(exc.value)
    assert "rounds of reflections" in str(exc.value)


def test_ordinary_arrangements_are_far_inside_the_budgets():
    arr = build_arrangement(chamfer(), 285 * DEG, mode="forward", start=START)
    assert arr.info["ray_rounds"] <= 3 and arr.info["rays"] <= 3 * 2 * 22
    plan = plan_reach(chamfer(), START, GOAL, directions_rad=DIRS, max_steps=3)
    assert len(plan.steps) == 2


def test_the_task_budget_names_itself(monkeypatch):
    monkeypatch.setattr(preimage, "TASK_WORK_BASE", 2_000)
    monkeypatch.setattr(preimage, "TASK_WORK_PER_EDGE", 0)
    with pytest.raises(PlanningBudgetExceeded) as exc:
        plan_reach(chamfer(), START, GOAL, directions_rad=DIRS, max_steps=3)
    msg = str(exc.value)
    assert "work budget (2000 arrangement segments" in msg and "docs/preimage.md" in msg
    assert isinstance(exc.value, NoPlan)


def test_directions_past_the_maximum_are_refused_before_any_projection():
    w = chamfer()
    t = time.perf_counter()
    dirs = [2 * math.pi * k / (MAX_DIRECTIONS + 1) for k in range(MAX_DIRECTIONS + 1)]
    with pytest.raises(PlanningBudgetExceeded, match=f"maximum of {MAX_DIRECTIONS}"):
        plan_reach(w, START, GOAL, directions_rad=dirs, max_steps=1)
    assert time.perf_counter() - t < 0.5


def test_backproject_reports_its_budget_not_an_internal_error(tmp_path):
    path = variant(tmp_path, "control error 8 deg", "control error 89.9999999 deg")
    proc = subprocess.run([sys.executable, "-m", "mplan.compiler.cli", "backproject", str(path),
                           "--task", "insert", "--direction", "285"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1
    assert "mplan: error: the strong backprojection under 285 deg" in proc.stderr
    assert "rounds of reflections" in proc.stderr and "internal" not in proc.stderr
