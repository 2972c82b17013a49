"""The front end: the text of a .plan file -> its model and its syntax diagnostics.

`read_plan` is the one entry (lint.py calls it; so do the tests). Two readers, one meaning:
`fastread.py` reads a clean file without Lark (the fast path, needed for large files);
anything it does not take goes to `parse.py`, Lark's LALR parser, which judges the file,
reports its syntax errors in words and blanks every broken declaration (`recover`). Both
readers build the model through the same functions of `build.py`.
"""

from __future__ import annotations

import dataclasses

from lark.exceptions import UnexpectedInput

from .build import build
from .diagnostics import Diagnostic
from .fastread import fast_build
from .model import PlanFile
from .parse import parser, recover


def read_plan(text: str, path: str) -> tuple[PlanFile, list[Diagnostic]]:
    """The model of `text` (without the declarations that hold syntax errors, whose names are
    its `broken_names`) and the syntax diagnostics, in source order."""
    plan = fast_build(text, path)  # clean files, without Lark; None: take the Lark path
    if plan is not None:
        return plan, []
    cleaned, syntax, broken = recover(text, path)
    plan = fast_build(cleaned, path)  # what is left after recovery is usually clean
    if plan is not None:
        return dataclasses.replace(plan, broken_names=broken), syntax
    return lark_read(cleaned, path, broken), syntax


def lark_read(text: str, path: str, broken_names: frozenset[str] = frozenset()) -> PlanFile:
    """The model Lark's parse tree of `text` builds (an empty model if it does not parse)."""
    try:
        tree = parser().parse(text)
    except UnexpectedInput:
        tree = None
    return build(tree, path, broken_names)
