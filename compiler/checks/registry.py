"""The rule registry: lint rules, each registered under the codes it can emit, and `check`,
which runs them all.

Rules never raise on odd input: a rule that meets something it cannot judge says nothing and
leaves it to the rule whose job it is.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator

from ..diagnostics import CODES, Diagnostic
from ..model import PlanFile

RULES: list[type[Rule]] = []


class Rule:
    """A lint rule. Subclasses set `codes` and implement `check`."""

    codes: tuple[str, ...] = ()

    def check(self, plan: PlanFile) -> Iterable[Diagnostic]:  # pragma: no cover - interface
        raise NotImplementedError


def rule(cls: type[Rule]) -> type[Rule]:
    """Register a rule class; its codes must be documented in the registry."""
    for code in cls.codes:
        assert code in CODES, f"{cls.__name__} emits undocumented code {code}"
    RULES.append(cls)
    return cls


def check(plan: PlanFile) -> list[Diagnostic]:
    """Every registered rule's diagnostics, sorted by position."""
    out: list[Diagnostic] = []
    for cls in RULES:
        out.extend(_checked(cls(), plan))
    return sorted(out, key=Diagnostic.sort_key)


def _checked(r: Rule, plan: PlanFile) -> Iterator[Diagnostic]:
    for d in r.check(plan):
        assert d.code in r.codes, f"{type(r).__name__} emitted {d.code} outside its codes"
        yield d
