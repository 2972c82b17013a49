"""The `compile`, `run`, `backproject` and `render` sub-commands of `mplan`.

Each function returns an exit code (0 ok, 1 errors in the input or no plan, 2 usage); all
printing happens here, never in the stages they call.
"""

from __future__ import annotations

import json
import math
import os
import sys

from mplan.runtime.scripting import NATURES, positive_count, seed_number

from .diagnostics import Diagnostic, render_text
from .outputs import (
    file_problem,
    folder_problem,
    generated_by_mplan,
    script_problem,
    write_atomically,
)

EXIT_OK, EXIT_ERRORS, EXIT_USAGE = 0, 1, 2


def register(sub) -> None:
    c = sub.add_parser("compile", help="plan, verify and emit runnable scripts (or JSON)")
    c.add_argument("file", metavar="FILE", help="the .plan file")
    c.add_argument("--task", metavar="NAME", help="only this task (default: every task)")
    c.add_argument("--emit", choices=("script", "json"), default="script",
                   help="script: one Python file per task in DIR; json: the plan document")
    c.add_argument("-o", "--output", metavar="OUT",
                   help="script: the folder (default build/); json: the file (default or '-': stdout)")
    c.add_argument("-k", "--keep-going", action="store_true",
                   help="write the output of the tasks that planned even if others did not (exit 1)")
    c.add_argument("--force", action="store_true",
                   help="overwrite DIR/<task>.py even if mplan did not write it")
    c.set_defaults(run=cmd_compile)

    r = sub.add_parser("run", help="compile in memory and execute in the simulator")
    r.add_argument("file", metavar="FILE", help="the .plan file")
    r.add_argument("--task", metavar="NAME", help="only this task (default: every task)")
    r.add_argument("--runs", type=positive_count, default=1,
                   help="executions per task, each from its own start (default 1)")
    r.add_argument("--nature", choices=NATURES, default="random",
                   help="how the simulator chooses within the errors: random, the cone's "
                        "extremes, or adversarially (default random)")
    r.add_argument("--seed", type=seed_number, default=0, help="seed of the first run, >= 0 (default 0)")
    r.add_argument("-k", "--keep-going", action="store_true",
                   help="run the tasks that planned even if others did not (exit 1)")
    r.set_defaults(run=cmd_run)

    b = sub.add_parser("backproject", help="print the strong backprojection of a task's goal")
    b.add_argument("file", metavar="FILE", help="the .plan file")
    b.add_argument("--task", metavar="NAME",
                   help="the reach task whose goal is backprojected (default: the file's only "
                        "reach task)")
    b.add_argument("--direction", metavar="DEG", type=direction_degrees, required=True,
                   help="commanded direction in degrees, CCW from +x (270, 270deg or '270 deg')")
    b.add_argument("--format", choices=("wkt", "geojson"), default="wkt",
                   help="wkt: the geometry as WKT (default); geojson: a GeoJSON Feature")
    b.set_defaults(run=cmd_backproject)

    from .render import cli as render_cli

    render_cli.register(sub)


def direction_degrees(text: str) -> float:
    """argparse type: a finite angle in degrees, written `270`, `270deg` or `270 deg`."""
    import argparse

    number = text.strip()
    if number.endswith("deg"):
        number = number[:-3].rstrip()
    try:
        value = float(number)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an angle in degrees: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"not a finite angle: {text!r}")
    return value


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


def _usage_error(message: str) -> int:
    print(f"mplan: error: {message}", file=sys.stderr)
    return EXIT_USAGE


def _selected_task_names(path: str, task: str | None) -> list[str] | None:
    """The names of the tasks a compile would plan (lint only), or None if lint cannot tell."""
    from .lint import lint_file
    from .pipeline import UnknownTask, select_tasks

    if not os.path.isfile(path):
        return None
    lint = lint_file(path)
    if lint.errors or lint.plan is None:
        return None
    try:
        return [t.name.text for t in select_tasks(lint.plan, task)]
    except UnknownTask:
        return None


def _destination_problem(args) -> str | None:
    """Why the output cannot be written, checked before any planning, or None."""
    if args.emit == "json":
        return None if args.output in (None, "-") else file_problem(args.output)
    folder = args.output or "build"
    problem = folder_problem(folder)
    if problem:
        return problem
    for name in _selected_task_names(args.file, args.task) or ():
        problem = script_problem(os.path.join(folder, f"{name}.py"), args.force)
        if problem:
            return problem
    return None


def _failed_task_names(result, task: str | None) -> list[str]:
    from .pipeline import select_tasks

    if result.lint.plan is None or result.lint.errors:
        return []
    planned = {t.name for t in result.tasks}
    return [t.name.text for t in select_tasks(result.lint.plan, task) if t.name.text not in planned]


def _stale_outputs(args, names) -> list[str]:
    """Outputs of an earlier compile for these tasks that this one leaves as they were."""
    if args.emit == "json":
        out = args.output
        return [out] if out not in (None, "-") and os.path.isfile(out) else []
    folder = args.output or "build"
    paths = [os.path.join(folder, f"{n}.py") for n in names]
    return [p for p in paths if os.path.isfile(p) and generated_by_mplan(p)]


def cmd_compile(args) -> int:
    """Check the destinations, plan, then write every output or none (`-k`: those that planned)."""
    from .codegen import plan_json, render_script

    problem = _destination_problem(args)
    if problem:
        return _usage_error(problem)
    result, code = _compile(args)
    if result is None or (code != EXIT_OK and (result.lint.errors or result.lint.plan is None)):
        return code
    failed = _failed_task_names(result, args.task)
    if failed and not args.keep_going:
        stale = _stale_outputs(args, failed + [t.name for t in result.tasks])
        _report_unwritten(failed, stale, keep_going=False)
        return EXIT_ERRORS
    if args.emit == "json":
        files = {} if args.output in (None, "-") else {args.output: plan_json(result)}
    else:
        folder = args.output or "build"
        files = {os.path.join(folder, f"{t.name}.py"): render_script(t, args.file) for t in result.tasks}
    try:
        write_atomically(files)
    except OSError as e:
        return _usage_error(f"nothing written: {e}")
    if args.emit == "json" and not files:
        sys.stdout.write(plan_json(result))
    for path in files:
        print(f"wrote {path}", file=sys.stderr)
    if failed:
        _report_unwritten(failed, _stale_outputs(args, failed) if args.emit == "script" else [],
                          keep_going=True)
        return EXIT_ERRORS
    return EXIT_OK


def _report_unwritten(failed: list[str], stale: list[str], *, keep_going: bool) -> None:
    names = ", ".join(failed)
    if keep_going:
        print(f"mplan: error: {len(failed)} task(s) did not plan and got no output: {names}",
              file=sys.stderr)
    else:
        print(f"mplan: error: nothing written: {len(failed)} task(s) did not plan: {names} "
              "(-k writes the tasks that did)", file=sys.stderr)
    if stale:
        print(f"mplan: note: left from an earlier compile, now stale: {', '.join(stale)}",
              file=sys.stderr)


def cmd_run(args) -> int:
    from mplan.runtime.scripting import run_program

    result, code = _compile(args)
    failed = _failed_task_names(result, args.task) if result is not None else []
    if code != EXIT_OK and not (args.keep_going and failed):
        return code
    progress = _Progress(sum(1 for _ in result.tasks) * args.runs) if sys.stderr.isatty() else None
    all_ok = True
    for task in result.tasks:
        # the nature turns every squeeze or push by up to the program's gripper error
        summary = run_program(task.program, runs=args.runs, nature=args.nature, seed=args.seed,
                              on_run=(lambda i, rec: progress.tick()) if progress else None)
        all_ok &= summary.ok
        if progress:
            progress.clear()
        steps = len(task.program.steps)
        head = (f"{task.name} ({task.kind}): {steps} step(s), "
                f"{summary.successes}/{summary.runs} runs reached the goal with certainty")
        if task.kind in ("squeeze", "push"):
            stated = bool(task.document.get("gripper_error_deg"))
            print(f"{head}; {_orientation_report(task.program, summary, stated, args)}")
        else:
            print(f"{head}; {_duration_report(summary.step_times, steps)}")
        for err in sorted(set(summary.errors))[:5]:
            print(f"  error: {err}")
    if failed:
        print(f"mplan: error: {len(failed)} task(s) did not plan and were not run: "
              f"{', '.join(failed)}", file=sys.stderr)
        return EXIT_ERRORS
    return EXIT_OK if all_ok else EXIT_ERRORS


def _orientation_report(program, summary, stated: bool, args) -> str:
    """Where the parts really ended: spread and worst deviation from the planned orientation."""
    from mplan.runtime.squeeze_physics import orientation_deviations

    source = "the task's gripper error" if stated else "the default margin floor"
    what = (f"{program.kind} errors within +-{math.degrees(program.gripper_error):.4g} deg "
            f"({source}, {args.nature})")
    if not summary.final_orientations or not program.final_orientations:
        return f"{what}: no final orientation observed"
    period = program.period or 2 * math.pi
    dev = orientation_deviations(summary.final_orientations, program.final_orientations, period)
    planned = math.degrees(min(program.final_orientations))
    return (f"{what}: final orientation spread {round(math.degrees(float(dev.max() - dev.min())), 9):.4g} "
            f"deg, worst deviation from the planned {planned:.6g} deg (mod "
            f"{math.degrees(period):.6g}) {round(math.degrees(float(abs(dev).max())), 9):.4g} deg")


def _duration_report(step_times, steps: int) -> str:
    """Mean time spent in each step (the runtime reports cumulative termination times)."""
    if not step_times:
        return "mean step durations [-]"
    mean_end = [sum(t[k] for t in step_times) / len(step_times) for k in range(steps)]
    durations = [b - a for a, b in zip([0.0, *mean_end[:-1]], mean_end, strict=True)]
    return (f"mean step durations [{', '.join(f'{d:.2f}' for d in durations)}], "
            f"cumulative [{', '.join(f'{m:.2f}' for m in mean_end)}]")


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

    from .lint import lint_file
    from .solvers.backprojection import ArrangementTooLarge, strong_backprojection
    from .world_build import goal_geometry, scene_world

    if not os.path.isfile(args.file):
        print(f"mplan: error: no such file: {args.file}", file=sys.stderr)
        return EXIT_USAGE
    lint = lint_file(args.file)
    _print_diagnostics([d for d in lint.diagnostics if d.is_error],
                       {lint.path: lint.source} if lint.source else {})
    if lint.errors or lint.plan is None:
        return EXIT_ERRORS
    task, problem = _reach_task(lint.plan, args.task)
    if problem:
        print(f"mplan: error: {problem} in {args.file}", file=sys.stderr)
        return EXIT_USAGE
    world = scene_world(lint.plan.scene(task.scene.text)).localized()  # as the planner does
    try:
        sb = strong_backprojection(world, world.to_local(goal_geometry(task)),
                                   math.radians(args.direction))
    except ArrangementTooLarge as e:  # a work budget (docs/preimage.md), not an internal error
        print(f"mplan: error: {e}", file=sys.stderr)
        return EXIT_ERRORS
    geom = world.to_world(getattr(sb, "geometry", sb))
    if args.format == "geojson":
        print(json.dumps({"type": "Feature", "geometry": mapping(geom),
                          "properties": {"task": task.name.text, "direction_deg": args.direction,
                                         "kind": "strong backprojection"}}, indent=2))
    else:
        print(geom.wkt)
    return EXIT_OK


def _reach_task(plan, name: str | None):
    """(the task to backproject, None) or (None, what is wrong)."""
    if name is None:
        reach = [t for t in plan.tasks if t.kind == "reach"]
        if len(reach) == 1:
            return reach[0], None
        names = ", ".join(t.name.text for t in reach)
        return None, (f"{len(reach)} reach tasks ({names}): choose one with --task" if reach
                      else "no reach task")
    task = plan.task(name)
    if task is None or task.kind != "reach":
        return None, f"{'no task' if task is None else 'not a reach task:'} '{name}'"
    return task, None


__all__ = ["register", "write_atomically", "Diagnostic"]
