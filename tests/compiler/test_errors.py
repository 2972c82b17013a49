"""Planning failures: each kind carries its diagnostic code, and the pipeline's one `except`
turns it into the message the user reads."""

from __future__ import annotations

import pytest

from mplan.compiler import errors
from mplan.compiler.diagnostics import CODES
from mplan.compiler.model import Name, Span, Task
from mplan.compiler.pipeline import planning_diagnostic

SPAN = Span("a.plan", 3, 6, 3, 11)
REACH = Task(Name("t", SPAN), scene=Name("s", SPAN), span=SPAN)
SQUEEZE = Task(Name("t", SPAN), squeeze=Name("blk", SPAN), span=SPAN)
PUSH = Task(Name("t", SPAN), push=Name("blk", SPAN), span=SPAN)


@pytest.mark.parametrize(("error", "task", "code", "message"), [
    (errors.NoPlan("why {x}"), REACH, "E700", "no plan for task 't': why {x}"),
    (errors.PlanningBudgetExceeded("budget"), REACH, "E700", "no plan for task 't': budget"),
    (errors.NoPlan("why", 0.1, 2), SQUEEZE, "E700", "no squeeze plan for task 't': why"),
    (errors.MarginBelowFloor("low", 1e-5, 3, 1e-4), PUSH, "E702",
     "no verified push plan for task 't': low"),
    (errors.DegeneratePart("flat"), SQUEEZE, "E700", "part 'blk' cannot be oriented: flat"),
    (errors.VerificationFailed("sim"), REACH, "E701", "the plan for task 't' failed verification: sim"),
    (errors.VerificationFailed("sim"), PUSH, "E701",
     "the push plan for task 't' failed verification: sim"),
    (errors.TaskWithoutKind(), Task(Name("t", SPAN), span=SPAN), "E204", "task 't' has no kind"),
])
def test_a_planning_failure_becomes_its_diagnostic_at_the_task(error, task, code, message):
    d = planning_diagnostic(error, task)
    assert (d.code, d.message, d.span) == (code, message, SPAN)
    assert d.hint == (errors.MarginBelowFloor.hint if code == "E702" else None)


def test_every_planning_failure_code_is_registered_and_the_solvers_raise_these_classes():
    from mplan.compiler.solvers import orient_search, part_model, preimage, squeeze
    from mplan.compiler.verify import reach
    from mplan.compiler.verify import squeeze as squeeze_verify

    kinds = [c for c in vars(errors).values()
             if isinstance(c, type) and issubclass(c, errors.PlanningError)]
    assert all(k.code in CODES for k in kinds)
    assert preimage.NoPlan is orient_search.NoPlan is squeeze.NoPlan is errors.NoPlan
    assert part_model.DegeneratePart is errors.DegeneratePart
    assert issubclass(errors.DegeneratePart, ValueError)
    assert reach.VerificationFailed is squeeze_verify.VerificationFailed is errors.VerificationFailed
