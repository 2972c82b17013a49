"""The `compile`, `run`, `backproject` and `render` sub-commands of `mplan`.

Each function returns an exit code (0 ok, 1 errors in the input or no plan, 2 usage); all
printing happens here, never in the stages they call.
"""

from __future__ import annotations

import json
import math
import os
import sys
import tempfile

from mplan.runtime.scripting import positive_count

from .diagnostics import Diagnostic, render_text

EXIT_OK, EXIT_ERRORS, EXIT_USAGE = 0, 1, 2


def register(sub) -> None:
    c = sub.add_parser("compile", help="plan, verify and emit runnable scripts (or JSON)")
    c.add_argument("file", metavar="FILE")
    c.add_argument("--task", metavar="NAME", help="only this task")
    c.add_argument("--emit", choices=("script", "json"), default="script",
                   help="script: one Python file per task in DIR; json: the plan document")
    c.add_argument("-o", "--output", metavar="OUT",
                   help="script: the folder (default build/); json: the file (default stdout)")
    c.set_defaults(run=cmd_compile)

    r = sub.add_parser("run", help="compile in memory and execute in the simulator")
    r.add_argument("file", metavar="FILE")
    r.add_argument("--task", metavar="NAME")
    r.add_argument("--runs", type=positive_count, default=1)
    r.add_argument("--nature", choices=("random", "extremes", "adversarial"), default="random")
    r.add_argument("--seed", type=int, default=0)
    r.set_defaults(run=cmd_run)

    b = sub.add_parser("backproject", help="print the strong backprojection of a task's goal")
    b.add_argument("file", metavar="FILE")
    b.add_argument("--task", metavar="NAME", required=True)
    b.add_argument("--direction", metavar="DEG", type=float, required=True,
                   help="commanded direction in degrees, CCW from +x")
    b.add_argument("--format", choices=("wkt", "geojson"), default="wkt")
    b.set_defaults(run=cmd_backproject)

    try:
        from .render import cli as render_cli
    except ImportError:
        return
    render_cli.register(sub)


def _print_diagnostics(diags, sources) -> None:
    if diags:
        print(render_text(diags, sources), file=sys.stderr)


def _compile(args):
    from .pipeline import UnknownTask, compile_file

    if not os.path.isfile(args.file):
        print(f"mplan: error: no such file: {args.file}", file=sys.stderr)
        return None, EXIT_USAGE
    try:
        result = compile_file(args.file, args.task)
    except UnknownTask as e:
        print(f"mplan: error: {e}", file=sys.stderr)
        return None, EXIT_USAGE
    sources = {result.lint.path: result.lint.source} if result.lint.source else {}
    _print_diagnostics(result.diagnostics, sources)
    if not result.ok:
        return result, EXIT_ERRORS
    if not result.tasks:
        print(f"mplan: {args.file} declares no task: nothing to do", file=sys.stderr)
    return result, EXIT_OK


def cmd_compile(args) -> int:
    from .codegen import plan_json, render_script

    result, code = _compile(args)
    if code != EXIT_OK:
        return code
    if args.emit == "json":
        text = plan_json(result)
        if args.output:
            write_atomically({args.output: text})
        else:
            sys.stdout.write(text)
        return EXIT_OK
    out_dir = args.output or "build"
    files = {os.path.join(out_dir, f"{t.name}.py"): render_script(t, args.file) for t in result.tasks}
    write_atomically(files)
    for path in files:
        print(f"wrote {path}", file=sys.stderr)
    return EXIT_OK


def write_atomically(files: dict[str, str]) -> None:
    """Write every file or none: all go to temporary files first, then each is renamed over
    its target. A failure before the renames leaves the targets untouched."""
    staged: list[tuple[str, str]] = []
    try:
        for path, text in files.items():
            folder = os.path.dirname(path) or "."
            os.makedirs(folder, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=".mplan-", suffix=".tmp", dir=folder)
            staged.append((tmp, path))  # before writing, so a failed write is cleaned up too
            with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
                f.write(text)
            os.chmod(tmp, 0o644)
    except BaseException:
        for tmp, _ in staged:
            if os.path.exists(tmp):
                os.unlink(tmp)
        raise
    for tmp, path in staged:
        os.replace(tmp, path)


def cmd_run(args) -> int:
    from mplan.runtime.scripting import run_program

    result, code = _compile(args)
    if code != EXIT_OK:
        return code
    progress = _Progress(sum(1 for _ in result.tasks) * args.runs) if sys.stderr.isatty() else None
    all_ok = True
    for task in result.tasks:
        summary = run_program(task.program, runs=args.runs, nature=args.nature, seed=args.seed,
                              on_run=(lambda i, rec: progress.tick()) if progress else None)
        all_ok &= summary.ok
        steps = len(task.program.steps)
        times = summary.step_times
        mean = [sum(t[k] for t in times) / len(times) for k in range(steps)] if times else []
        mean_text = ", ".join(f"{m:.2f}" for m in mean) if mean else "-"
        if progress:
            progress.clear()
        print(f"{task.name} ({task.kind}): {steps} step(s), mean termination times [{mean_text}], "
              f"{summary.successes}/{summary.runs} runs reached the goal with certainty")
        for err in sorted(set(summary.errors))[:5]:
            print(f"  error: {err}")
    return EXIT_OK if all_ok else EXIT_ERRORS


class _Progress:
    """A one-line progress bar on stderr (only on a terminal)."""

    def __init__(self, total: int):
        self.total, self.done = max(total, 1), 0

    def tick(self) -> None:
        self.done += 1
        width = 30
        filled = width * self.done // self.total
        sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total}")
        sys.stderr.flush()

    def clear(self) -> None:
        sys.stderr.write("\r" + " " * 60 + "\r")


def cmd_backproject(args) -> int:
    from shapely.geometry import mapping

    from .geometry import goal_geometry, scene_world
    from .lint import lint_file
    from .solvers.backprojection import strong_backprojection

    if not os.path.isfile(args.file):
        print(f"mplan: error: no such file: {args.file}", file=sys.stderr)
        return EXIT_USAGE
    lint = lint_file(args.file)
    _print_diagnostics([d for d in lint.diagnostics if d.is_error],
                       {lint.path: lint.source} if lint.source else {})
    if lint.errors or lint.plan is None:
        return EXIT_ERRORS
    task = lint.plan.task(args.task)
    if task is None or task.kind != "reach":
        what = "no task" if task is None else "not a reach task:"
        print(f"mplan: error: {what} '{args.task}' in {args.file}", file=sys.stderr)
        return EXIT_USAGE
    if not math.isfinite(args.direction):
        print("mplan: error: --direction must be a finite number of degrees", file=sys.stderr)
        return EXIT_USAGE
    world = scene_world(lint.plan.scene(task.scene.text)).localized()  # as the planner does
    sb = strong_backprojection(world, world.to_local(goal_geometry(task)),
                               math.radians(args.direction))
    geom = world.to_world(getattr(sb, "geometry", sb))
    if args.format == "geojson":
        print(json.dumps({"type": "Feature", "geometry": mapping(geom),
                          "properties": {"task": task.name.text, "direction_deg": args.direction,
                                         "kind": "strong backprojection"}}, indent=2))
    else:
        print(geom.wkt)
    return EXIT_OK


__all__ = ["register", "write_atomically", "Diagnostic"]
