"""Planning failures: what the planners and verifiers raise when a task gets no verified plan.

Each kind carries the diagnostic code it becomes and how its message reads, so the pipeline
turns any of them into a diagnostic at the task with one `except PlanningError`. A template
names the task (`{task}`), the part (`{part}`), the kind of plan (`{plan}`: "plan" for a reach
task, "squeeze plan" or "push plan" for an orienting one) and the failure's own reason
(`{reason}`: the exception's message).
"""

from __future__ import annotations


class PlanningError(Exception):
    """A task for which no verified plan can be emitted."""

    code = "E700"
    template = "{reason}"
    hint: str | None = None

    def describe(self, *, task: str, plan: str, part: str = "") -> str:
        """The diagnostic's message for this failure in the named task."""
        return self.template.format(task=task, plan=plan, part=part, reason=self)


class NoPlan(PlanningError):
    """No plan satisfies the request; the message says why (e.g. the best margin, or why no
    motion within the step limit reaches the goal)."""

    template = "no {plan} for task '{task}': {reason}"

    def __init__(self, message: str, best_margin_rad: float | None = None,
                 best_steps: int | None = None):
        super().__init__(message)
        self.best_margin_rad, self.best_steps = best_margin_rad, best_steps


class PlanningBudgetExceeded(NoPlan):
    """Planning stopped at a work budget; the message names the budget and the likely cause."""


class MarginBelowFloor(NoPlan):
    """Every plan's margin is below the physical floor: it would exploit rounding."""

    code = "E702"
    template = "no verified {plan} for task '{task}': {reason}"
    hint = ("state what the gripper can do with `gripper error <angle> deg` (the margin floor is "
            "then that error), or round the part's coordinates so that features that should be "
            "equal are written equal")

    def __init__(self, message: str, best_margin_rad: float, best_steps: int, floor_rad: float):
        super().__init__(message, best_margin_rad, best_steps)
        self.floor_rad = floor_rad


class DegeneratePart(PlanningError, ValueError):
    """The part has fewer than three non-collinear vertices or zero area."""

    template = "part '{part}' cannot be oriented: {reason}"


class VerificationFailed(PlanningError):
    """A plan failed verification; the message says which check and how."""

    code = "E701"
    template = "the {plan} for task '{task}' failed verification: {reason}"


class TaskWithoutKind(PlanningError):
    """A task that asks for no kind of plan (lint reports it first, as E204)."""

    code = "E204"
    template = "task '{task}' has no kind"
