"""What a generated script's `main()` does: run its program N times and report.

Kept in the runtime so generated scripts stay short and readable and depend only on
`mplan.runtime`. `mplan run` uses the same loop.
"""

from __future__ import annotations

import importlib
import json
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass, field

from .interpreter import ExecutionError, execute
from .program import Program
from .simulator import Simulator

NATURES = ("random", "extremes", "adversarial")


@dataclass
class RunSummary:
    task: str
    runs: int = 0
    successes: int = 0
    step_times: list[list[float]] = field(default_factory=list)  # per run, per step
    errors: list[str] = field(default_factory=list)
    #: squeeze / push: the true final orientation of each run, when the robot reports one
    final_orientations: list[float] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.runs > 0 and self.successes == self.runs


def load_factory(spec: str) -> Callable[[], object]:
    """`module:factory` -> the callable (importable from sys.path)."""
    module_name, sep, attr = spec.partition(":")
    if not sep or not module_name or not attr:
        raise ValueError(f"--robot wants MODULE:FACTORY, not {spec!r}")
    module = importlib.import_module(module_name)
    factory = module
    for part in attr.split("."):
        factory = getattr(factory, part)
    if not callable(factory):
        raise ValueError(f"{spec} is not callable")
    return factory


#: Control interval of the scripts, as a fraction of the scene's diagonal: short enough that a
#: step ends soon after its predicate holds, long enough that a run takes a few hundred
#: intervals. (Soundness does not depend on it: the I-state update holds for any interval.)
RELATIVE_DT = 1.0 / 250.0
#: Time limit of one run, in scene diagonals travelled at unit speed.
RELATIVE_MAX_TIME = 200.0


def default_timing(program: Program) -> tuple[float, float]:
    """(dt, max_time) for a program: relative to the scene's size for reach programs."""
    if program.world is None:
        return 0.05, 1000.0
    size = program.world.size
    return size * RELATIVE_DT, size * RELATIVE_MAX_TIME


def run_program(program: Program, *, runs: int = 1, nature: str = "random", seed: int = 0,
                robot_factory: Callable[[], object] | None = None, dt: float | None = None,
                max_time: float | None = None, on_run: Callable[[int, dict], None] | None = None,
                gripper_error: float = 0.0) -> RunSummary:
    """Execute `runs` times, each with a fresh robot; `on_run(i, record)` after each run.

    `gripper_error`: the simulator's nature turns every squeeze / push by up to this angle."""
    default_dt, default_max = default_timing(program)
    dt = default_dt if dt is None else dt
    max_time = default_max if max_time is None else max_time
    summary = RunSummary(program.task)
    for i in range(runs):
        robot = robot_factory() if robot_factory else Simulator(program, nature=nature, seed=seed + i,
                                                                gripper_error=gripper_error)
        events: list[dict] = []
        record: dict = {"run": i, "seed": seed + i, "nature": nature if not robot_factory else None}
        try:
            result = execute(program, robot, dt=dt, max_time=max_time, trace=events.append)
        except ExecutionError as e:
            record.update(ok=False, error=f"{type(e).__name__}: {e}")
            summary.errors.append(record["error"])
        else:
            times = [float(s.time) for s in result.steps]
            record.update(ok=bool(result.goal_certain), steps=[_step_record(s) for s in result.steps])
            summary.step_times.append(times)
            summary.successes += bool(result.goal_certain)
            true_orientation = getattr(robot, "orientation", None)
            if program.kind != "reach" and isinstance(true_orientation, float):
                record["final_orientation_rad"] = true_orientation
                summary.final_orientations.append(true_orientation)
        record["events"] = len(events)
        summary.runs += 1
        if on_run:
            on_run(i, record)
    return summary


def _step_record(step) -> dict:
    out = {"time": float(step.time), "certain": bool(getattr(step, "certain", True))}
    state = getattr(step, "istate", None)
    if state is not None and hasattr(state, "wkt"):
        out["istate"] = state.wkt
    elif state is not None:
        out["istate_deg"] = [math.degrees(a) for a in state]
    return out


def describe_step(step) -> str:
    op = type(step).__name__
    if op == "MotionCommand":
        return f"move {math.degrees(step.direction):g} deg until {step.termination}"
    return f"{op.lower()} at {math.degrees(step.angle):g} deg"


def script_main(program: Program, argv: list[str] | None = None, *, prog: str | None = None) -> int:
    """The generated script's command line: exit 0 only if every run ended certain."""
    import argparse

    parser = argparse.ArgumentParser(prog=prog, description=f"Run the mplan program for task "
                                                            f"'{program.task}' ({program.kind}).")
    parser.add_argument("--runs", type=positive_count, default=1, help="how many executions (default 1)")
    parser.add_argument("--nature", choices=NATURES, default="random",
                        help="how the simulator's nature chooses (default random)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first run (default 0)")
    parser.add_argument("--robot", metavar="MODULE:FACTORY",
                        help="a callable returning a Robot, called once per run")
    parser.add_argument("--json", action="store_true", help="print a machine-readable trace")
    args = parser.parse_args(argv)
    try:
        factory = load_factory(args.robot) if args.robot else None
    except (ImportError, AttributeError, ValueError) as e:
        parser.error(f"cannot load robot {args.robot!r}: {e}")
    records: list[dict] = []

    def report(i: int, record: dict) -> None:
        records.append(record)
        if args.json:
            return
        if record["ok"]:
            times = ", ".join(f"{s['time']:.2f}" for s in record["steps"])
            print(f"run {i}: goal certain (step times {times})")
        else:
            print(f"run {i}: FAILED: {record.get('error', 'goal not certain from the I-state')}")

    if not args.json:
        print(f"task {program.task} ({program.kind}), {len(program.steps)} step(s):")
        for k, step in enumerate(program.steps, 1):
            print(f"  {k}. {describe_step(step)}")
    summary = run_program(program, runs=args.runs, nature=args.nature, seed=args.seed,
                          robot_factory=factory, on_run=report)
    if args.json:
        json.dump({"task": program.task, "kind": program.kind, "runs": records,
                   "successes": summary.successes}, sys.stdout, indent=2)
        print()
    else:
        print(f"{summary.successes}/{summary.runs} runs ended with the goal certain")
    return 0 if summary.ok else 1


def positive_count(text: str) -> int:
    """argparse type: a whole number of at least 1."""
    import argparse

    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError("must be at least 1")
    return value
