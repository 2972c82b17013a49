"""mplan runtime: the bottom floor shared by generated programs (never imports mplan.compiler).

Generated programs import only this package: they rebuild their `Program` with
`Program.from_literal` and run it with `execute` on any `Robot` (for instance a `Simulator`).
"""

from .interpreter import (
    ExecutionError,
    InconsistentReadings,
    Result,
    RobotFault,
    StepResult,
    StepTimeout,
    execute,
)
from .program import MotionCommand, Program, Push, Squeeze
from .robot import Reading, Robot
from .simulator import Simulator
from .watchdog import Watchdog
from .world import World

__all__ = [
    "ExecutionError",
    "InconsistentReadings",
    "MotionCommand",
    "Program",
    "Push",
    "Reading",
    "Result",
    "Robot",
    "RobotFault",
    "Simulator",
    "Squeeze",
    "StepResult",
    "StepTimeout",
    "Watchdog",
    "World",
    "execute",
]
