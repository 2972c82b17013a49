"""End to end: every example compiles, and every generated script reaches its goal with
certainty for 200 seeds under each nature, run as a subprocess (`python build/insert.py
--runs 200 --nature adversarial`)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from mplan.compiler.cli import main

pytestmark = pytest.mark.slow  # every script for hundreds of seeds under each nature

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = sorted((ROOT / "examples").glob("*.plan"))
NATURES = ("random", "extremes", "adversarial")
RUNS = 200


@pytest.fixture(scope="module")
def build(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("build")
    for example in EXAMPLES:
        assert main(["compile", str(example), "-o", str(out)]) == 0, example
    return out


def _run(script: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(script), *args], capture_output=True, text=True,
                          timeout=1800, env={**os.environ, "PYTHONHASHSEED": "0"})


def test_every_example_compiles_to_one_script_per_task(build):
    from mplan.compiler.lint import lint_file

    expected = {t.name.text for e in EXAMPLES for t in lint_file(str(e)).plan.tasks}
    assert {p.stem for p in build.glob("*.py")} == expected
    assert len(expected) >= 6


def test_every_script_succeeds_for_200_seeds_under_each_nature(build):
    jobs = [(script, nature) for script in sorted(build.glob("*.py")) for nature in NATURES]
    with ThreadPoolExecutor(max_workers=max(1, min(4, os.cpu_count() or 1))) as pool:
        procs = list(pool.map(lambda job: _run(job[0], "--runs", str(RUNS), "--nature", job[1],
                                               "--json"), jobs))
    failures = []
    for (script, nature), proc in zip(jobs, procs, strict=True):
        if proc.returncode != 0:
            failures.append(f"{script.name} --nature {nature}: exit {proc.returncode}\n"
                            f"{proc.stdout[-2000:]}{proc.stderr[-2000:]}")
            continue
        trace = json.loads(proc.stdout)
        assert trace["successes"] == RUNS and len(trace["runs"]) == RUNS
        assert {r["seed"] for r in trace["runs"]} == set(range(RUNS))
        assert all(r["ok"] for r in trace["runs"])
    assert not failures, "\n".join(failures)


def test_script_without_arguments_runs_once_and_prints_the_outcome(build):
    proc = _run(build / "insert.py")
    assert proc.returncode == 0, proc.stderr
    assert "1/1 runs ended with the goal certain" in proc.stdout
    assert "move 15 deg until stick" in proc.stdout or "until stick" in proc.stdout


def test_script_rejects_bad_arguments_with_exit_2(build):
    for args in (["--runs", "0"], ["--nature", "kind"], ["--robot", "nocolon"],
                 ["--robot", "no_such_module_xyz:factory"], ["--bogus"]):
        proc = _run(build / "orient_block.py", *args)
        assert proc.returncode == 2, (args, proc.stdout, proc.stderr)
        assert "Traceback" not in proc.stderr


def test_script_is_reproducible_per_seed(build):
    a = _run(build / "drop.py", "--runs", "3", "--seed", "7", "--nature", "random", "--json")
    b = _run(build / "drop.py", "--runs", "3", "--seed", "7", "--nature", "random", "--json")
    assert a.returncode == b.returncode == 0
    assert json.loads(a.stdout) == json.loads(b.stdout)


ROBOT_MODULE = '''
"""A squeezing robot with its own physics: the part turns, by small steps, in the direction
in which its width along the jaws decreases (no mplan code involved)."""
import atexit
import json
import math
import os
import random

PART = [(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (0.0, 1.0)]
CALLS = []


def width(theta):
    xs = [x * math.cos(theta) - y * math.sin(theta) for x, y in PART]
    return max(xs) - min(xs)


class Squeezer:
    def __init__(self, orientation):
        self.orientation = orientation

    def move(self, direction, duration):
        raise RuntimeError("a squeezing robot does not move")

    def squeeze(self, angle):
        CALLS.append(angle)
        # width along the jaw direction of the part at orientation x is width(x - angle)
        rel = self.orientation - angle
        step = 1e-4
        while True:
            here = width(rel)
            if width(rel + step) < here - 1e-15:
                rel += step
            elif width(rel - step) < here - 1e-15:
                rel -= step
            else:
                break
        self.orientation = rel + angle


_rng = random.Random(5)
ROBOTS = []


def factory():
    robot = Squeezer(_rng.uniform(0, 2 * math.pi))
    ROBOTS.append(robot)
    return robot


@atexit.register
def _report():
    with open(os.environ["ROBOT_REPORT"], "w") as f:
        json.dump({"final_deg": [math.degrees(r.orientation) % 360 for r in ROBOTS],
                   "squeezes_deg": [math.degrees(a) for a in CALLS]}, f)
'''


def test_script_drives_a_robot_given_by_module_factory(build, tmp_path):
    (tmp_path / "my_robot.py").write_text(ROBOT_MODULE)
    report = tmp_path / "report.json"
    env = {**os.environ, "PYTHONPATH": f"{tmp_path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}",
           "ROBOT_REPORT": str(report)}
    proc = subprocess.run([sys.executable, str(build / "orient_block.py"), "--robot",
                           "my_robot:factory", "--runs", "5", "--json"],
                          capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    trace = json.loads(proc.stdout)
    assert trace["successes"] == 5
    # the robot's own physics agrees with the plan: every part ends at 135 deg mod 180 deg
    # (0 deg then 45 deg: the long side ends across the second squeeze)
    seen = json.loads(report.read_text())
    assert seen["squeezes_deg"] == pytest.approx([0.0, 45.0] * 5)
    assert len(seen["final_deg"]) == 5
    for x in seen["final_deg"]:
        assert min(abs((x - 135.0) % 180.0), 180.0 - abs((x - 135.0) % 180.0)) < 0.05
