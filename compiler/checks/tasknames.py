"""Task names become file names: `build/<task>.py` must not shadow what the scripts import.

A generated script runs with its own folder first on `sys.path`, so a script named after a
module (`mplan.py`, `numpy.py`, `json.py`) is imported instead of that module by every script
beside it, and a Python keyword (`class.py`) cannot be imported at all. Lint rejects such names
(E220) rather than renaming the script behind the user's back.
"""

from __future__ import annotations

import keyword
import sys

from ..diagnostics import Diagnostic
from ..model import PlanFile
from .registry import Rule, rule

#: Top-level packages a generated script imports outside the standard library: mplan.runtime
#: and its dependencies (a test checks this against what a script actually loads).
SCRIPT_PACKAGES = frozenset({"mplan", "numpy", "shapely"})


def shadowing_reason(name: str) -> str | None:
    """Why a script named `name`.py would break the scripts beside it, or None."""
    if keyword.iskeyword(name):
        return "is a Python keyword: a script of that name cannot be imported"
    if name in SCRIPT_PACKAGES:
        return f"would shadow the '{name}' package that every generated script imports"
    if name in sys.stdlib_module_names:
        return (f"would shadow the standard library module '{name}' for every generated script "
                "in the same folder")
    return None


@rule
class TaskNames(Rule):
    codes = ("E220",)

    def check(self, plan: PlanFile):
        for task in plan.tasks:
            name = task.name.text
            reason = shadowing_reason(name)
            if reason:
                yield Diagnostic("E220", f"task name '{name}' {reason}", task.name.span,
                                 hint=f"rename the task, e.g. '{name}_task' (its script is {name}.py)")
