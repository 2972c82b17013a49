"""The `mplan` command: argument parsing, output and exit codes only.

Exit codes: 0 success (warnings allowed), 1 errors in the input (or warnings with --strict,
or a plan that cannot be made), 2 usage or internal failure.
"""

from __future__ import annotations

import argparse
import sys

from .diagnostics import render_json, render_text
from .lint import lint_file, plan_files

EXIT_OK, EXIT_ERRORS, EXIT_USAGE = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # usage errors exit 2 with one line and the usage
        self.print_usage(sys.stderr)
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def _build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="mplan", description="Compile manipulation plans under uncertainty.")
    p.add_argument("--version", action="version", version=f"mplan {_version()}")
    p.add_argument("--debug", action="store_true",
                   help="on an internal error, show its traceback (default: one line, exit 2)")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    lint = sub.add_parser("lint", help="check .plan files and print diagnostics")
    lint.add_argument("paths", nargs="+", metavar="PATH", help="files or folders (recursing into *.plan)")
    lint.add_argument("--format", choices=("text", "json"), default="text",
                      help="text: gcc-style lines with the source and carets (default); "
                           "json: one array of diagnostics")
    lint.add_argument("--strict", action="store_true", help="treat warnings as errors (exit 1)")
    lint.set_defaults(run=cmd_lint)

    _add_later_commands(sub)
    for command in sub.choices.values():  # `mplan compile --debug ...` works as well
        command.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                             help="on an internal error, show its traceback")
    return p


def _add_later_commands(sub) -> None:
    """Sub-commands that live in their own modules (compile, run, backproject, render)."""
    from . import commands

    commands.register(sub)


def cmd_lint(args) -> int:
    files = plan_files(args.paths)
    if not files:
        print("mplan: error: no .plan files found", file=sys.stderr)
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


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("mplan")
    except PackageNotFoundError:  # running from a source tree that was never installed
        return "unknown"


def main(argv: list[str] | None = None) -> int:
    parser = _build_parser()
    args = parser.parse_args(argv)
    try:
        return args.run(args)
    except KeyboardInterrupt:
        print("mplan: interrupted", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:
        return EXIT_OK
    except Exception as e:  # noqa: BLE001 - an internal failure is one line, never a traceback
        if getattr(args, "debug", False):
            raise
        print(f"mplan: internal error: {type(e).__name__}: {e} (run with --debug for the "
              "traceback)", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
