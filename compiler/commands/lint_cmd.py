"""`mplan lint PATH...`: check .plan files and folders and print their diagnostics."""

from __future__ import annotations

import sys

from ..diagnostics import render_json, render_text
from ..lint import lint_file, plan_files
from .common import EXIT_ERRORS, EXIT_OK, EXIT_USAGE, error


def register(sub) -> None:
    lint = sub.add_parser("lint", help="check .plan files and print diagnostics")
    lint.add_argument("paths", nargs="+", metavar="PATH", help="files or folders (recursing into *.plan)")
    lint.add_argument("--format", choices=("text", "json"), default="text",
                      help="text: gcc-style lines with the source and carets (default); "
                           "json: one array of diagnostics")
    lint.add_argument("--strict", action="store_true", help="treat warnings as errors (exit 1)")
    lint.set_defaults(run=cmd_lint)


def cmd_lint(args) -> int:
    files = plan_files(args.paths)
    if not files:
        error("no .plan files found")
        return EXIT_USAGE
    results = [lint_file(f) for f in files]
    diags = [d for r in results for d in r.diagnostics]
    if args.format == "json":
        print(render_json(diags))
    elif diags:
        print(render_text(diags, {r.path: r.source for r in results if r.source is not None}))
        print()  # the summary stands apart from the last caret or hint line
    errors = sum(d.count for d in diags if d.is_error)
    warnings = sum(d.count for d in diags) - errors
    if args.format == "text":
        sys.stdout.flush()  # the diagnostics come before the summary, also in `2>&1 | less`
        print(f"{len(files)} file{'s' * (len(files) != 1)} checked: "
              f"{errors:,} error{'s' * (errors != 1)}, {warnings:,} warning{'s' * (warnings != 1)}",
              file=sys.stderr)
    if errors or (args.strict and warnings):
        return EXIT_ERRORS
    return EXIT_OK
