"""Robots that misbehave: every fault is reported (which call, which run, the exception), counted
as a failed run, and the other runs go on; a wall-clock watchdog bounds every call and the
script; a robot that reports `moving=True` for ever is stopped by the step's own time bound."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
from shapely.geometry import LineString, box

from mplan.runtime import (
    MotionCommand,
    Program,
    Reading,
    RobotFault,
    Squeeze,
    StepTimeout,
    Watchdog,
    World,
    execute,
)
from mplan.runtime.interpreter import BOUND_SLACK_INTERVALS
from mplan.runtime.program import TIME_BOUND_FACTOR, step_time_bound
from mplan.runtime.scripting import run_program, script_main
from tests.helpers.box_robot import BoxRobot

DOWN = -math.pi / 2
WORLD = World((0, 0, 10, 10), friction_coefficient=0.0, control_error=0.0, sensing_error=0.5)
FLOOR = LineString([(2, 0), (8, 0)])


def reach_program(time_bound=None):
    return Program("floor", "reach", (MotionCommand(DOWN, "stick", FLOOR, None, time_bound),),
                   world=WORLD, start=box(4, 5, 6, 8), goal=FLOOR)


class Faulty(BoxRobot):
    """A box robot whose k-th move (1-based) returns `bad` (or raises it, if an exception)."""

    def __init__(self, bad, at=3):
        super().__init__((5.0, 6.0))
        self.bad, self.at = bad, at

    def move(self, direction, duration):
        reading = super().move(direction, duration)
        if self.moves != self.at:
            return reading
        if isinstance(self.bad, BaseException):
            raise self.bad
        return self.bad(reading) if callable(self.bad) else self.bad


BAD_READINGS = {
    "raises": (ValueError("motor stalled"), "raised ValueError: motor stalled"),
    "three numbers": (lambda r: Reading((*r.position, 0.0), r.moving), "is not two numbers"),
    "a string": (lambda r: Reading("5,6", r.moving), "is not two numbers"),
    "a string of two": (lambda r: Reading("56", r.moving), "is not two numbers"),
    "None position": (lambda r: Reading(None, r.moving), "is not two numbers"),
    "bools": (lambda r: Reading((True, False), r.moving), "is not two numbers"),
    "nan": (lambda r: Reading((math.nan, 5.0), r.moving), "non-finite"),
    "None reading": (None, "not a Reading"),
    "a tuple": ((5.0, 6.0), "not a Reading"),
    "moving int": (lambda r: Reading(r.position, 1), "is not a bool"),
    "moving str": (lambda r: Reading(r.position, "no"), "is not a bool"),
    "moving None": (lambda r: Reading(r.position, None), "is not a bool"),
}


@pytest.mark.parametrize("case", sorted(BAD_READINGS))
def test_each_bad_move_is_a_robot_fault_naming_the_call(case):
    bad, message = BAD_READINGS[case]
    with pytest.raises(RobotFault, match="step 1, interval 3") as info:
        execute(reach_program(), Faulty(bad), dt=0.1)
    assert message in str(info.value)
    if case == "raises":
        assert "robot.move(-1.5708, 0.1)" in str(info.value)


class Unprintable(Exception):
    def __str__(self):
        raise RuntimeError("no text")


class HostileReading(Reading):
    @property
    def position(self):
        raise OSError("sensor unplugged")


class Hostile:
    def __getattr__(self, name):
        raise RuntimeError(f"no {name} today")

    def __repr__(self):
        raise RuntimeError("no repr")


def test_hostile_objects_are_faults_not_tracebacks():
    with pytest.raises(RobotFault, match="cannot be shown"):
        execute(reach_program(), Faulty(Unprintable()), dt=0.1)
    with pytest.raises(RobotFault, match="the reading cannot be read: OSError: sensor unplugged"):
        execute(reach_program(), Faulty(lambda r: HostileReading.__new__(HostileReading)), dt=0.1)
    with pytest.raises(RobotFault, match="has no move"):
        execute(reach_program(), Hostile(), dt=0.1)
    summary = run_program(reach_program(), runs=2, robot_factory=Hostile, dt=0.1)
    assert summary.runs == 2 and summary.successes == 0
    assert "Hostile that cannot be shown" in summary.errors[0] and "no move() method" in summary.errors[0]


def test_readings_of_numpy_numbers_and_bools_are_accepted():
    robot = Faulty(lambda r: Reading(np.array(r.position), np.bool_(r.moving)), at=2)
    assert execute(reach_program(), robot, dt=0.1).goal_certain


def test_run_program_reports_every_fault_and_goes_on():
    # run 2's robot raises in move(), run 4's factory raises, run 5's factory returns a string
    made = {"n": 0}

    def factory():
        made["n"] += 1
        if made["n"] == 4:
            raise OSError("no robot on port 4")
        if made["n"] == 5:
            return "/home/user"
        return Faulty(RuntimeError("emergency stop")) if made["n"] == 2 else BoxRobot((5.0, 6.0))

    records = []
    summary = run_program(reach_program(), runs=6, robot_factory=factory, dt=0.1,
                          on_run=lambda n, rec: records.append(rec))
    assert summary.runs == 6 and summary.successes == 3 and not summary.ok
    assert [r["run"] for r in records] == [1, 2, 3, 4, 5, 6]
    assert [r["ok"] for r in records] == [True, False, True, False, False, True]
    assert records[1]["error"] == ("robot fault: step 1, interval 3: robot.move(-1.5708, 0.1) "
                                   "raised RuntimeError: emergency stop")
    assert summary.errors[1] == "run 4: robot fault: the robot factory factory() raised OSError: no robot on port 4"
    assert "returned '/home/user' (str), not a robot: it has no move() method" in records[4]["error"]
    json.dumps(records)


def test_squeeze_that_raises_is_a_fault():
    class Jammed:
        def squeeze(self, angle):
            raise TimeoutError("jaws jammed")

    prog = Program("rect", "squeeze", (Squeeze(0.0), Squeeze(0.5)), part=((0, 0), (2, 0), (2, 1), (0, 1)),
                   period=math.pi, final_orientations=(0.0,))
    summary = run_program(prog, runs=2, robot_factory=Jammed)
    assert summary.runs == 2 and summary.successes == 0
    assert summary.errors[0] == "run 1: robot fault: step 1: robot.squeeze(0) raised TimeoutError: jaws jammed"


def test_watchdog_abandons_a_call_that_sleeps():
    class Sleeper(BoxRobot):
        def move(self, direction, duration):
            if self.moves == 2:
                time.sleep(30)
            return super().move(direction, duration)

    t0 = time.monotonic()
    summary = run_program(reach_program(), runs=2, dt=0.1, call_timeout=0.3,
                          robot_factory=lambda: Sleeper((5.0, 6.0)))
    elapsed = time.monotonic() - t0
    assert elapsed < 5.0, elapsed
    assert summary.runs == 2 and summary.successes == 0
    assert "step 1, interval 3: robot.move(-1.5708, 0.1) timed out" in summary.errors[0]
    assert "0.3 s" in summary.errors[0]


def test_script_timeout_bounds_all_runs_together():
    class Slow(BoxRobot):
        def move(self, direction, duration):
            time.sleep(0.01)
            return super().move(direction, duration)

    t0 = time.monotonic()
    summary = run_program(reach_program(), runs=10, dt=0.1, script_timeout=0.5,
                          robot_factory=lambda: Slow((5.0, 6.0)))
    assert time.monotonic() - t0 < 3.0
    assert summary.runs == 10 and summary.successes < 10
    assert any("the script's time limit" in e for e in summary.errors)
    assert "not started" in summary.errors[-1]


def test_watchdog_returns_values_and_reraises_errors():
    for dog in (Watchdog(1.0), Watchdog(None), Watchdog(None, 5.0)):
        assert dog.call(lambda a, b: a + b, 2, 3) == 5
        with pytest.raises(KeyError):
            dog.call({}.__getitem__, "x")
    with pytest.raises(ValueError):
        Watchdog(-1.0)


@pytest.mark.parametrize("call_timeout", [None, 10.0])
def test_runs_succeed_with_and_without_the_call_watchdog(call_timeout):
    summary = run_program(reach_program(), runs=3, dt=0.1, call_timeout=call_timeout,
                          robot_factory=lambda: BoxRobot((5.0, 6.0)))
    assert summary.ok and summary.successes == 3, summary.errors


def test_script_text_output_names_run_and_fault_once(capsys):
    class Jammed:
        def squeeze(self, angle):
            raise TimeoutError("jaws jammed")

    import types

    module = types.ModuleType("jammed_robot")
    module.make = Jammed
    sys.modules["jammed_robot"] = module
    try:
        assert script_main(SQUEEZE, ["--robot", "jammed_robot:make", "--timeout", "0"]) == 1
    finally:
        del sys.modules["jammed_robot"]
    out = capsys.readouterr().out
    assert "run 1: FAILED: robot fault: step 1: robot.squeeze(0) raised TimeoutError: jaws jammed" in out
    assert "0/1 runs ended with the goal certain" in out


class Slider:
    """Reports `moving=True` for ever, at a position that stays consistent with the I-state."""

    def __init__(self, position=(5.0, 6.0)):
        self.position, self.moves = position, 0

    def move(self, direction, duration):
        self.moves += 1
        return Reading(self.position, True)


def test_moving_for_ever_stops_at_the_steps_time_bound():
    bound, dt = 3.0, 0.1
    robot = Slider()
    with pytest.raises(StepTimeout, match="step 1 .*its time bound"):
        execute(reach_program(time_bound=bound), robot, dt=dt, max_time=1e6)
    # bound / dt intervals plus the documented slack, not max_time / dt = 10^7
    assert abs(robot.moves - (bound / dt + BOUND_SLACK_INTERVALS)) <= 1


def test_compiled_step_bounds_are_a_few_times_the_simulated_times():
    from mplan.compiler.pipeline import compile_file
    from mplan.runtime.scripting import default_timing

    (task,) = compile_file("examples/funnel.plan", "drop").tasks
    program = task.program
    records = program.verification["simulation"]["steps"]
    for step, rec in zip(program.steps, records, strict=True):
        assert rec["longest_time"] > 0
        assert step.time_bound == pytest.approx(max(TIME_BOUND_FACTOR * rec["longest_time"],
                                                    0.01 * program.world.size))
    again = Program.from_literal(program.to_literal())
    assert [s.time_bound for s in again.steps] == [s.time_bound for s in program.steps]
    # a robot that slides for ever is stopped after bound / dt intervals, not max_time / dt
    start = program.start.representative_point()
    robot = Slider((start.x, start.y))
    dt, max_time = default_timing(program)
    with pytest.raises(StepTimeout, match="its time bound"):
        execute(program, robot, dt=dt, max_time=max_time)
    assert abs(robot.moves - (program.steps[0].time_bound / dt + BOUND_SLACK_INTERVALS)) <= 1
    assert robot.moves < max_time / dt / 10


def test_step_time_bound_has_a_floor():
    assert step_time_bound(0.0, 100.0) == pytest.approx(1.0)
    assert step_time_bound(10.0, 100.0) == pytest.approx(40.0)
    with pytest.raises(ValueError):
        MotionCommand(DOWN, "stick", FLOOR, None, math.inf)


ROBOTS = '''
import math, time
from mplan.runtime import Reading

class _R:
    def squeeze(self, angle):
        pass
    def move(self, direction, duration):
        return Reading((5.0, 6.0), True)

def raises_in_squeeze():
    class R(_R):
        def squeeze(self, angle):
            raise ValueError("jaw " + "x" * 5)
    return R()

def three():
    class R(_R):
        def squeeze(self, angle):
            print("robot chatter on stdout")
    return R()

def broken():
    raise RuntimeError("no robot today")
'''


@pytest.fixture()
def robot_module(tmp_path, monkeypatch):
    (tmp_path / "badrobots.py").write_text(textwrap.dedent(ROBOTS))
    monkeypatch.syspath_prepend(str(tmp_path))
    return tmp_path


SQUEEZE = Program("rect", "squeeze", (Squeeze(0.0), Squeeze(0.5)), part=((0, 0), (2, 0), (2, 1), (0, 1)),
                  period=math.pi, final_orientations=(0.0,))


@pytest.mark.parametrize("spec, message", [
    ("os:getcwd", "returned '"),
    ("badrobots:raises_in_squeeze", "raised ValueError: jaw xxxxx"),
    ("badrobots:broken", "raised RuntimeError: no robot today"),
])
def test_script_json_stays_valid_and_names_each_fault(robot_module, capsys, spec, message):
    assert script_main(SQUEEZE, ["--robot", spec, "--runs", "3", "--json"]) == 1
    out = capsys.readouterr().out
    doc = json.loads(out)
    assert doc["successes"] == 0 and [r["run"] for r in doc["runs"]] == [1, 2, 3]
    assert all(message in r["error"] and "robot fault" in r["error"] for r in doc["runs"])


def test_robot_prints_do_not_break_json(robot_module, capsys):
    assert script_main(SQUEEZE, ["--robot", "badrobots:three", "--runs", "2", "--json"]) in (0, 1)
    captured = capsys.readouterr()
    json.loads(captured.out)
    assert "robot chatter" in captured.err


@pytest.mark.parametrize("argv", [["--seed", "-1"], ["--timeout", "-2"], ["--timeout", "nan"],
                                  ["--script-timeout", "inf"], ["--seed", "1.5"]])
def test_script_rejects_bad_numbers_with_a_usage_error(capsys, argv):
    with pytest.raises(SystemExit) as info:
        script_main(SQUEEZE, argv)
    assert info.value.code == 2
    assert "Traceback" not in capsys.readouterr().err


def test_run_program_rejects_a_negative_seed():
    with pytest.raises(ValueError, match="seed"):
        run_program(SQUEEZE, seed=-1)


def test_generated_script_survives_os_getcwd_as_robot(tmp_path):
    from mplan.compiler.cli import main

    out = tmp_path / "b"
    assert main(["compile", "examples/rectangle.plan", "-o", str(out)]) == 0
    proc = subprocess.run([sys.executable, str(out / "orient_block.py"), "--robot", "os:getcwd",
                           "--runs", "2", "--json"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    doc = json.loads(proc.stdout)
    assert [r["ok"] for r in doc["runs"]] == [False, False]
    assert "not a robot: it has no squeeze() method" in doc["runs"][0]["error"]
