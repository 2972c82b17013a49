"""Execute a compiled `Program` on any `Robot`, terminating every step from the I-state alone.

For each `MotionCommand` the interpreter commands `robot.move(u, dt)` repeatedly, updates the
position I-state with each `Reading` (see `istate.PositionIState`) and applies the step's
termination action as soon as its predicate holds on the I-state:

* "stick": the robot reports it did not move during the last interval AND every possible
  position where the robot can stick under u (the I-state intersected with the sticking edges
  and vertices) lies in the subgoal;
* "sense": every possible position lies in the subgoal.

The true state is never consulted. A step that does not terminate within the time budget
raises `StepTimeout`; readings that contradict the model (an empty I-state) raise
`InconsistentReadings`.

For `Squeeze` (and `Push`) steps it calls the robot and images the orientation I-state through
the squeeze function.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from shapely.geometry.base import BaseGeometry

from .istate import OrientationIState, PositionIState, push_function, squeeze_function
from .program import MotionCommand, Program, Push, Squeeze
from .robot import Reading, Robot


class ExecutionError(RuntimeError):
    """Execution of a program failed."""


class StepTimeout(ExecutionError):
    """A step's termination predicate did not hold within the time budget."""


class InconsistentReadings(ExecutionError):
    """The readings contradict the model: no position is consistent with them."""


@dataclass
class StepResult:
    index: int
    step: Squeeze | Push | MotionCommand
    time: float  # program time at which the step terminated
    duration: float  # time spent in the step
    moves: int  # number of move intervals
    istate: Any  # BaseGeometry (reach) or tuple of orientations / None (squeeze)
    certain: bool  # the step's subgoal holds on the final I-state


@dataclass
class Result:
    program: Program
    steps: list[StepResult] = field(default_factory=list)
    time: float = 0.0
    final_istate: Any = None  # BaseGeometry (reach) or tuple of orientations (squeeze / push)
    goal_certain: bool = False  # final I-state inside the task goal / equals the final orientations
    orientation_source: str | None = None  # "physics" or "program" (squeeze tasks)


def _event(trace, **kw):
    if trace is not None:
        trace(kw)


def _bounds(g: BaseGeometry):
    return None if g.is_empty else [float(b) for b in g.bounds]


def _check_reading(reading, step_index: int) -> None:
    if not isinstance(reading, Reading):
        raise InconsistentReadings(f"step {step_index}: robot.move returned {reading!r}, not a Reading")
    x, y = reading.position
    if not (math.isfinite(x) and math.isfinite(y)):
        raise InconsistentReadings(f"step {step_index}: non-finite reading {reading.position}")


def execute(
    program: Program,
    robot: Robot,
    *,
    dt: float = 0.05,
    max_time: float = 1000.0,
    trace: Callable[[dict], None] | None = None,
) -> Result:
    """Run `program` on `robot`. `max_time` bounds the total commanded motion time."""
    if dt <= 0:
        raise ValueError("dt must be positive")
    if program.kind == "reach":
        return _execute_reach(program, robot, dt, max_time, trace)
    return _execute_orientation(program, robot, trace)


def _execute_reach(program: Program, robot: Robot, dt: float, max_time: float, trace) -> Result:
    world = program.world
    if world is None or program.start is None:
        raise ExecutionError("a reach program needs a world and a start region")
    result = Result(program)
    istate = PositionIState.initial(world, program.start)
    if istate.is_empty:
        raise InconsistentReadings("the start region does not meet free space")
    t = 0.0
    for k, step in enumerate(program.steps):
        if not isinstance(step, MotionCommand):
            raise ExecutionError(f"step {k}: {type(step).__name__} in a reach program")
        u = step.direction
        t0, moves = t, 0
        _event(trace, event="step_start", step=k, t=t, direction=u, termination=step.termination)
        while True:
            if t + dt > max_time + 1e-12:
                raise StepTimeout(
                    f"step {k} ({step.termination}, u={math.degrees(u):.2f} deg) did not terminate "
                    f"within max_time={max_time} (I-state bounds {_bounds(istate.region)})"
                )
            reading = robot.move(u, dt)
            _check_reading(reading, k)
            t += dt
            moves += 1
            istate = istate.update(reading, dt, u, step.reachable)
            if istate.is_empty:
                raise InconsistentReadings(
                    f"step {k} at t={t:.3f}: reading {reading.position} (moving={reading.moving}) "
                    "is inconsistent with the I-state"
                )
            if step.termination == "stick":
                done = (not reading.moving) and istate.inside(step.subgoal)
            else:
                done = istate.inside(step.subgoal)
            _event(trace, event="interval", step=k, t=t, reading=list(reading.position),
                   moving=reading.moving, istate_bounds=_bounds(istate.region),
                   istate_area=float(istate.region.area), terminated=done)
            if done:
                break
        result.steps.append(StepResult(k, step, t, t - t0, moves, istate.region, True))
        _event(trace, event="step_end", step=k, t=t, istate_bounds=_bounds(istate.region))
    result.time = t
    result.final_istate = istate.region
    result.goal_certain = program.goal is not None and istate.inside(program.goal)
    _event(trace, event="done", t=t, goal_certain=result.goal_certain)
    return result


def _execute_orientation(program: Program, robot: Robot, trace) -> Result:
    if program.part is None:
        raise ExecutionError(f"a {program.kind} program needs the part polygon")
    result = Result(program)
    oi = OrientationIState(program.period or 2 * math.pi)
    squeeze_fn, push_fn = squeeze_function(), push_function()
    source = "physics"
    for k, step in enumerate(program.steps):
        if isinstance(step, Squeeze):
            robot.squeeze(step.angle)
            fn = squeeze_fn
        elif isinstance(step, Push):
            push = getattr(robot, "push", None)
            if push is None:
                raise ExecutionError(f"step {k}: the robot cannot push")
            push(step.angle)
            fn = push_fn
        else:
            raise ExecutionError(f"step {k}: {type(step).__name__} in a {program.kind} program")
        oi = oi.after(fn, program.part, step.angle)
        if fn is None:
            source = "program"
        _event(trace, event="squeeze" if isinstance(step, Squeeze) else "push", step=k,
               angle=step.angle, orientations=list(oi.values) if oi.known else None)
        result.steps.append(StepResult(k, step, 0.0, 0.0, 0, oi.values, oi.known))
    finals = program.final_orientations
    if not oi.known and finals and source == "program":
        # No squeeze physics in this runtime: the orientation set after the whole plan is the
        # planner's verified claim (program.final_orientations), by construction of the plan.
        oi = oi.with_values(finals)
    result.final_istate = oi.values
    result.orientation_source = source
    result.goal_certain = bool(finals) and oi.equals(finals)
    if result.steps:
        result.steps[-1].istate = oi.values
        result.steps[-1].certain = result.goal_certain
    _event(trace, event="done", orientations=list(oi.values) if oi.known else None,
           goal_certain=result.goal_certain)
    return result


__all__ = ["ExecutionError", "InconsistentReadings", "Result", "StepResult", "StepTimeout", "execute"]
