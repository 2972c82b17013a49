"""Code generation: verified plans -> runnable Python scripts and the JSON plan document.

Scripts come from the Jinja2 template `templates/script.py.j2` (package data). Output is
deterministic: the same input gives byte-identical scripts.
"""

from __future__ import annotations

import json
import math
import pprint
from functools import lru_cache

import jinja2

from mplan.runtime.program import FORMAT as PROGRAM_FORMAT

from ..pipeline import CompiledTask, CompileResult

VERSION = "0.1.0"


@lru_cache(maxsize=1)
def _environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.PackageLoader("mplan.compiler.codegen", "templates"),
        trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True,
        undefined=jinja2.StrictUndefined, autoescape=False,
    )


def _step_line(i: int, step: dict) -> str:
    if step["op"] == "move":
        return (f"{i}. move {step['direction_deg']:g} deg "
                f"({step['direction_rad']:.6f} rad) until {step['termination']}")
    return f"{i}. {step['op']} at {step['angle_deg']:g} deg ({step['angle_rad']:.6f} rad)"


def _literal(value) -> str:
    """A Python literal of plain data, stable and readable."""
    return pprint.pformat(_clean(value), width=96, sort_dicts=False, indent=1)


def _clean(value):
    if isinstance(value, float):
        if math.isnan(value) or math.isinf(value):
            raise ValueError("a plan literal cannot hold NaN or infinity")
        return value + 0.0  # no negative zero
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if hasattr(value, "item"):  # numpy scalars
        return _clean(value.item())
    return value


def render_script(task: CompiledTask, source: str) -> str:
    literal = task.program.to_literal()
    text = _environment().get_template("script.py.j2").render(
        task=task.name, kind=task.kind, source=source, version=VERSION, format=PROGRAM_FORMAT,
        step_lines=[_step_line(i, s) for i, s in enumerate(literal["steps"], 1)],
        program_literal=_literal(literal),
    )
    return text


def plan_json(result: CompileResult) -> str:
    return json.dumps(_clean(result.document()), indent=2) + "\n"
