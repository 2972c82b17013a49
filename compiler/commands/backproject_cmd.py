"""`mplan backproject FILE --direction DEG`: print the strong backprojection of a reach
task's goal, as WKT or a GeoJSON Feature (in the scene's own coordinates)."""

from __future__ import annotations

import argparse
import json
import math

from ..lint import lint_file
from .common import EXIT_ERRORS, EXIT_OK, error, input_problem, print_diagnostics, usage_error


def register(sub) -> None:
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


def direction_degrees(text: str) -> float:
    """argparse type: a finite angle in degrees, written `270`, `270deg` or `270 deg`."""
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


def cmd_backproject(args) -> int:
    from ..geometry import goal_geometry, scene_world
    from ..solvers.backprojection import ArrangementTooLarge, strong_backprojection

    problem = input_problem(args.file)
    if problem:
        return usage_error(problem)
    lint = lint_file(args.file)
    print_diagnostics([d for d in lint.diagnostics if d.is_error], lint)
    if lint.errors or lint.plan is None:
        return EXIT_ERRORS
    task, problem = _reach_task(lint.plan, args.task)
    if problem:
        return usage_error(f"{problem} in {args.file}")
    world = scene_world(lint.plan.scene(task.scene.text)).localized()  # as the planner does
    try:
        sb = strong_backprojection(world, world.to_local(goal_geometry(task)),
                                   math.radians(args.direction))
    except ArrangementTooLarge as e:  # a work budget (docs/preimage.md), not an internal error
        error(str(e))
        return EXIT_ERRORS
    _print_geometry(world.to_world(getattr(sb, "geometry", sb)), task, args)
    return EXIT_OK


def _print_geometry(geom, task, args) -> None:
    if args.format == "geojson":
        from shapely.geometry import mapping

        print(json.dumps({"type": "Feature", "geometry": mapping(geom),
                          "properties": {"task": task.name.text, "direction_deg": args.direction,
                                         "kind": "strong backprojection"}}, indent=2))
    else:
        print(geom.wkt)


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
