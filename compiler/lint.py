"""Lint a file: read, parse, build, check. Returns the model (or None) and all diagnostics."""

from __future__ import annotations

import dataclasses
import gc
import os
from dataclasses import dataclass

from lark.exceptions import UnexpectedInput

from .build import build
from .checks import check
from .diagnostics import Diagnostic
from .fastread import fast_build
from .model import PlanFile, Span
from .parse import parser, recover


@dataclass(frozen=True)
class LintResult:
    path: str
    source: str | None
    plan: PlanFile | None
    diagnostics: tuple[Diagnostic, ...]

    @property
    def errors(self) -> tuple[Diagnostic, ...]:
        return tuple(d for d in self.diagnostics if d.is_error)


def lint_text(text: str, path: str) -> LintResult:
    # The model is a tree of many small frozen objects and no cycles: the cyclic collector
    # would only walk the growing heap again and again (a quarter of the time on big files).
    collecting = gc.isenabled()
    gc.disable()
    try:
        return _lint_text(text, path)
    finally:
        if collecting:
            gc.enable()


def _lint_text(text: str, path: str) -> LintResult:
    plan = fast_build(text, path)  # clean files, without Lark; None: take the Lark path
    if plan is not None:
        syntax: list[Diagnostic] = []
    else:
        cleaned, syntax, broken = recover(text, path)
        plan = fast_build(cleaned, path)
        if plan is not None:
            plan = dataclasses.replace(plan, broken_names=broken)
        else:
            try:
                tree = parser().parse(cleaned)
            except UnexpectedInput:
                tree = None
            plan = build(tree, path, broken)
    diags = list(syntax) + check(plan)
    return LintResult(path, text, plan, tuple(sorted(diags, key=Diagnostic.sort_key)))


def lint_file(path: str) -> LintResult:
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as e:
        return LintResult(path, None, None,
                          (Diagnostic("E001", f"cannot read the file: {e.strerror or e}", Span.unknown(path)),))
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data[: e.start].count(b"\n") + 1
        col = e.start - (data.rfind(b"\n", 0, e.start) + 1) + 1
        return LintResult(path, None, None, (Diagnostic(
            "E001", f"the file is not UTF-8 text (byte 0x{data[e.start]:02x})",
            Span(path, line, col, line, col + 1), hint="save the file as UTF-8"),))
    if "\x00" in text:
        i = text.index("\x00")
        line = text.count("\n", 0, i) + 1
        col = i - (text.rfind("\n", 0, i) + 1) + 1
        return LintResult(path, text, None, (Diagnostic(
            "E001", "the file contains a NUL character: it is not a text file",
            Span(path, line, col, line, col + 1)),))
    return lint_text(text, path)


def plan_files(paths: list[str]) -> list[str]:
    """Files named, and every *.plan below folders named, in a stable order."""
    out: list[str] = []
    for p in paths:
        if os.path.isdir(p):
            for root, dirs, files in os.walk(p):
                dirs.sort()
                out.extend(os.path.join(root, f) for f in sorted(files) if f.endswith(".plan"))
        else:
            out.append(p)
    return out
