"""`mplan compile --emit json`, `mplan run` and `mplan backproject`: documents, exit codes and
values checked against the solvers' own guarantees and against formulas."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
import shapely
from shapely.geometry import LineString, Point, Polygon, shape

from mplan.compiler.cli import main
from mplan.runtime.squeeze_physics import simulate_squeeze

ROOT = Path(__file__).resolve().parents[2]
EX = ROOT / "examples"


def _json(capsys, *argv) -> dict:
    assert main(list(argv)) == 0
    return json.loads(capsys.readouterr().out)


def test_squeeze_document_for_the_rectangle(capsys):
    doc = _json(capsys, "compile", str(EX / "rectangle.plan"), "--emit", "json")
    assert doc["format"] == "mplan-plan/1" and doc["units"] == "cm"
    (task,) = doc["tasks"]
    assert task["name"] == "orient_block" and task["kind"] == "squeeze" and task["part"] == "block"
    angles = [s["angle_deg"] for s in task["steps"]]
    assert [s["action"] for s in task["steps"]] == ["squeeze", "squeeze"]
    assert angles[0] == 0.0 and all(0 <= a < 180 for a in angles)
    assert task["period_deg"] == pytest.approx(180.0)
    # closed form of the rectangle's margin: (pi/2 - 2 atan(1/2)) / 4
    assert task["margin_deg"] == pytest.approx(math.degrees((math.pi / 2 - 2 * math.atan(0.5)) / 4),
                                               abs=1e-6)
    # every start ends in one of the final orientations (independent physics, 360 starts)
    part = [(0, 0), (2, 0), (2, 1), (0, 1)]
    finals = task["final_orientations_deg"]
    assert len(finals) == 2 and all(0 <= f < 360 for f in finals)
    for k in range(360):
        x = math.radians(k + 0.5)
        for a in angles:
            x = simulate_squeeze(part, x, math.radians(a))
        d = min(abs((math.degrees(x) - f + 180) % 360 - 180) for f in finals)
        assert d < 1e-6
    ver = task["verification"]
    assert ver["simulation"]["runs"] >= 10000 and ver["simulation"]["passed"] == ver["simulation"]["runs"]
    assert ver["exact"]["passed"] is True


def test_reach_document_for_the_chamfered_hole(capsys):
    doc = _json(capsys, "compile", str(EX / "chamfered_hole.plan"), "--task", "insert", "--emit", "json")
    (task,) = doc["tasks"]
    assert task["kind"] == "reach" and task["scene"] == "chamfered_hole"
    assert len(task["steps"]) == 2
    start = shape(task["start"])
    first, last = task["steps"]
    for step in task["steps"]:
        assert step["action"] == "move" and step["termination"]["type"] == "stick"
        assert shape(step["preimage"]).is_valid
    # the start box lies in the first preimage; the last subgoal is the goal edge
    assert shape(first["preimage"]).buffer(1e-6).covers(start)
    assert shape(last["subgoal"]).equals(LineString([(44, 5), (56, 5)]))
    sim = task["verification"]["simulation"]
    assert sim["successes"] == sim["runs"] >= 2000
    assert set(sim["per_nature"]) == {"random", "extremes", "adversarial"}


def test_unknown_task_is_a_usage_error(capsys):
    assert main(["compile", str(EX / "rectangle.plan"), "--task", "nope", "--emit", "json"]) == 2
    assert "no task 'nope'" in capsys.readouterr().err


def test_missing_file_is_a_usage_error(capsys):
    assert main(["compile", "no/such.plan"]) == 2


def test_task_without_plan_gives_exit_1_and_a_diagnostic_at_the_task(tmp_path, capsys):
    src = tmp_path / "stuck.plan"
    src.write_text(
        "scene box {\n    bounds (0, 0) (10, 10)\n    friction 2\n    control error 60 deg\n}\n"
        "task t {\n    scene box\n    start box (2, 2) (8, 8)\n    goal edge (0, 0) (1, 0)\n"
        "    max steps 2\n}\n")
    assert main(["compile", str(src), "--emit", "json"]) == 1
    captured = capsys.readouterr()
    assert captured.out == ""
    assert f"{src}:6:6: error: no plan for task 't'" in captured.err and "[E700]" in captured.err


def test_gripper_error_beyond_the_best_margin_names_it(tmp_path, capsys):
    src = tmp_path / "g.plan"
    src.write_text("part block { polygon (0,0) (2,0) (2,1) (0,1) }\n"
                   "task t {\n  squeeze block\n  gripper error 30 deg\n}\n")
    assert main(["compile", str(src), "--emit", "json"]) == 1
    err = capsys.readouterr().err
    assert "E700" in err and "margin" in err and f"{src}:2:6" in err


def test_emit_json_to_a_file(tmp_path, capsys):
    out = tmp_path / "plan.json"
    assert main(["compile", str(EX / "bracket.plan"), "--emit", "json", "-o", str(out)]) == 0
    doc = json.loads(out.read_text())
    kinds = {t["name"]: t["kind"] for t in doc["tasks"]}
    assert kinds == {"orient_bracket": "squeeze", "push_bracket": "push"}
    push = next(t for t in doc["tasks"] if t["kind"] == "push")
    assert push["period_deg"] == pytest.approx(360.0) and len(push["final_orientations_deg"]) == 1


def test_backproject_wkt_is_the_no_compliance_triangle(tmp_path, capsys):
    """A floor goal of width W far from every wall: SB under straight down is the triangle
    of height W / (2 tan theta) above it (the formula of the seed's peg-in-hole figure)."""
    theta = 10.0
    src = tmp_path / "floor.plan"
    src.write_text(
        "scene open {\n    bounds (0, 0) (100, 100)\n    friction 0\n"
        f"    control error {theta} deg\n}}\n"
        "task t {\n    scene open\n    start point (50, 20)\n    goal edge (45, 0) (55, 0)\n}\n")
    assert main(["backproject", str(src), "--task", "t", "--direction", "270"]) == 0
    geom = shapely.from_wkt(capsys.readouterr().out.strip())
    triangle = Polygon([(45, 0), (55, 0), (50, 5 / math.tan(math.radians(theta)))])
    polys = [g for g in getattr(geom, "geoms", [geom]) if g.geom_type == "Polygon"]
    assert len(polys) == 1
    assert polys[0].symmetric_difference(triangle).area < 1e-6 * triangle.area


def test_backproject_geojson(capsys):
    assert main(["backproject", str(EX / "funnel.plan"), "--task", "drop", "--direction", "270",
                 "--format", "geojson"]) == 0
    feature = json.loads(capsys.readouterr().out)
    assert feature["type"] == "Feature"
    geom = shape(feature["geometry"])
    assert geom.is_valid and geom.area > 0
    assert geom.buffer(1e-6).covers(Point(50, 50))  # the funnel guides the middle into the throat


def test_backproject_usage_errors(capsys):
    assert main(["backproject", str(EX / "rectangle.plan"), "--task", "orient_block",
                 "--direction", "0"]) == 2
    assert "not a reach task" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["backproject", str(EX / "funnel.plan"), "--task", "drop"])
    assert exc.value.code == 2


def test_run_prints_a_summary_per_task_without_a_progress_bar_when_piped():
    proc = subprocess.run([sys.executable, "-m", "mplan.compiler.cli", "run", str(EX / "funnel.plan"),
                           "--runs", "3", "--nature", "adversarial"], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert any(line.startswith("drop (reach): 1 step(s)") and "3/3 runs" in line for line in lines)
    assert any(line.startswith("enter_throat (reach)") and "3/3 runs" in line for line in lines)
    assert "\r" not in proc.stderr  # no progress bar on a pipe


def test_unknown_subcommand_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["frobnicate"])
    assert exc.value.code == 2
