"""`mplan render FILE [--task NAME] -o OUT.svg|OUT.html`: pictures of compiled plans.

Exit codes: 0 written; 1 errors in the input (nothing is written) or a task without a plan
(an SVG is not written; an HTML report is, showing the failure in that task's section);
2 usage (no such file or task, several tasks for one SVG, unknown output format).
"""

from __future__ import annotations

import os
import sys

from ..diagnostics import render_text

EXIT_OK, EXIT_ERRORS, EXIT_USAGE = 0, 1, 2
FORMATS = ("svg", "html")


def register(sub) -> None:
    r = sub.add_parser("render", help="draw a task as SVG, or every task of a file as an HTML report")
    r.add_argument("file", metavar="FILE", help="the .plan file")
    r.add_argument("--task", metavar="NAME", help="the task to draw (needed for SVG when the file has several)")
    r.add_argument("-o", "--output", metavar="OUT", required=True,
                   help="OUT.svg: one task's picture; OUT.html: the report of every task")
    r.add_argument("--format", choices=FORMATS,
                   help="svg or html (default: from the extension of OUT)")
    r.set_defaults(run=cmd_render)


def _error(message: str) -> None:
    print(f"mplan: error: {message}", file=sys.stderr)


def output_format(path: str, given: str | None) -> str | None:
    if given:
        return given
    ext = os.path.splitext(path)[1].lower().lstrip(".")
    return {"svg": "svg", "html": "html", "htm": "html"}.get(ext)


def cmd_render(args) -> int:
    from ..commands import write_atomically
    from ..lint import lint_file
    from ..pipeline import UnknownTask, compile_file, select_tasks

    fmt = output_format(args.output, args.format)
    if fmt is None:
        _error(f"cannot tell the format of {args.output!r}: use .svg or .html, or --format")
        return EXIT_USAGE
    if not os.path.isfile(args.file):
        _error(f"no such file: {args.file}")
        return EXIT_USAGE
    early = lint_file(args.file)  # cheap: usage errors are reported before any planning
    if early.plan is not None and not early.errors:
        try:
            select_tasks(early.plan, args.task)
        except UnknownTask as e:
            _error(str(e))
            return EXIT_USAGE
        if fmt == "svg" and args.task is None and len(early.plan.tasks) > 1:
            names = ", ".join(t.name.text for t in early.plan.tasks)
            _error(f"{args.file} has {len(early.plan.tasks)} tasks ({names}): choose one with "
                   f"--task, or write an .html report of all")
            return EXIT_USAGE
    try:
        result = compile_file(args.file, args.task)
    except UnknownTask as e:
        _error(str(e))
        return EXIT_USAGE
    lint = result.lint
    sources = {lint.path: lint.source} if lint.source else {}
    if result.diagnostics:
        print(render_text(result.diagnostics, sources), file=sys.stderr)
    if lint.errors or lint.plan is None:
        return EXIT_ERRORS
    if not result.ok and (fmt == "svg" or not result.tasks):
        return EXIT_ERRORS
    if not result.tasks:
        _error(f"{args.file} has no tasks to draw")
        return EXIT_ERRORS
    if fmt == "svg":
        from . import task_svg

        text = task_svg(result.tasks[0], plan=lint.plan)
    else:
        from . import report_html

        text = report_html(result)
    write_atomically({args.output: text})
    print(f"wrote {args.output}", file=sys.stderr)
    return EXIT_OK if result.ok else EXIT_ERRORS


__all__ = ["cmd_render", "output_format", "register"]
