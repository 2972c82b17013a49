"""Units and ranges: angles carry units, friction and errors are in range, counts are counts."""

from __future__ import annotations

import math
from math import isfinite

from ..diagnostics import Diagnostic
from ..model import (
    Angle,
    BoxShape,
    DiscShape,
    GoalEdge,
    PlanFile,
    PointShape,
    PolygonShape,
    Task,
)
from . import Rule, rule
from .names import did_you_mean

KNOWN_UNITS = ("unitless", "mm", "cm", "m", "in", "ft", "um")
TERMINATIONS = ("auto", "stick", "sense")


def _angles(plan: PlanFile):
    """Every (angle, what it is) in the file."""
    for s in plan.scenes:
        if s.friction_angle:
            yield s.friction_angle, "friction angle"
        if s.control_error:
            yield s.control_error, "control error"
    for t in plan.tasks:
        if t.gripper_error:
            yield t.gripper_error, "gripper error"
        if t.directions and t.directions.count is None:
            for a in t.directions.angles:
                yield a, "direction"


@rule
class AngleUnits(Rule):
    codes = ("E300",)

    def check(self, plan: PlanFile):
        for angle, what in _angles(plan):
            if angle.unit is None:
                yield Diagnostic("E300", f"the {what} {angle.number.text} has no unit",
                                 angle.span, hint=f"write `{angle.number.text} deg` or "
                                                  f"`{angle.number.text} rad`")


def _in_quarter_turn(angle: Angle) -> bool:
    return 0.0 <= angle.radians < math.pi / 2


@rule
class SceneRanges(Rule):
    codes = ("E301", "E302", "E303", "E304")

    def check(self, plan: PlanFile):
        for s in plan.scenes:
            if s.friction is not None and s.friction.value < 0:
                yield Diagnostic("E301", f"friction coefficient {s.friction.text} is negative",
                                 s.friction.span, hint="mu is 0 (frictionless) or more")
            fa = s.friction_angle
            if fa is not None and fa.unit is not None and not _in_quarter_turn(fa):
                yield Diagnostic("E302", f"friction angle {fa.degrees:g} deg is not in [0, 90) deg",
                                 fa.span)
            ce = s.control_error
            if ce is not None and ce.unit is not None and not _in_quarter_turn(ce):
                yield Diagnostic("E303", f"control error {ce.degrees:g} deg is not in [0, 90) deg",
                                 ce.span, hint="it is the half-angle of the cone of actual directions")
            se = s.sensing_error
            if se is not None and se.value < 0:
                yield Diagnostic("E304", f"sensing error {se.text} is negative", se.span,
                                 hint="it is the radius of the sensing disc: 0 or more")


@rule
class TaskRanges(Rule):
    codes = ("E305", "E306", "E307")

    def check(self, plan: PlanFile):
        for t in plan.tasks:
            yield from self._task(t)

    def _task(self, t: Task):
        d = t.directions
        if d is not None and d.count is not None:
            c = d.count
            if not c.is_integer or c.value < 1:
                yield Diagnostic("E305", f"directions {c.text} is not a positive whole count",
                                 c.span, hint="give a count like `directions 24` or a list of "
                                              "angles like `directions 180 deg, 270 deg`")
        if d is not None and d.count is None and not d.angles:
            yield Diagnostic("E305", "directions lists no direction", d.span,
                             hint="give a count like `directions 24` or a list of angles like "
                                  "`directions 180 deg, 270 deg`")
        ms = t.max_steps
        if ms is not None and (not ms.is_integer or ms.value < 1):
            yield Diagnostic("E306", f"max steps {ms.text} is not a whole number of at least 1",
                             ms.span)
        ge = t.gripper_error
        if ge is not None and ge.unit is not None and not _in_quarter_turn(ge):
            yield Diagnostic("E307", f"gripper error {ge.degrees:g} deg is not in [0, 90) deg",
                             ge.span)


@rule
class Settings(Rule):
    codes = ("E206", "E309")

    def check(self, plan: PlanFile):
        if plan.units is not None and plan.units.name.text not in KNOWN_UNITS:
            n = plan.units.name
            yield Diagnostic("E309", f"unknown units '{n.text}'", n.span,
                             hint=did_you_mean(n.text, KNOWN_UNITS)
                             or f"one of: {', '.join(KNOWN_UNITS)}")
        for t in plan.tasks:
            if t.terminate is not None and t.terminate.text not in TERMINATIONS:
                n = t.terminate
                yield Diagnostic("E206", f"unknown termination '{n.text}'", n.span,
                                 hint=did_you_mean(n.text, TERMINATIONS)
                                 or "one of: auto, stick, sense")


def shapes(plan: PlanFile):
    """Every shape in the file with what it is (for size and polygon checks)."""
    for s in plan.scenes:
        if s.bounds:
            yield s.bounds, f"the bounds of scene '{s.name.text}'"
        for o in s.obstacles:
            yield o.shape, f"obstacle '{o.name.text}'"
    for t in plan.tasks:
        if t.start is not None:
            yield t.start, f"the start region of task '{t.name.text}'"
        for g in t.goals:
            if hasattr(g, "shape"):
                yield g.shape, f"the goal region of task '{t.name.text}'"
    for p in plan.parts:
        if p.polygon:
            yield p.polygon, f"part '{p.name.text}'"


@rule
class Sizes(Rule):
    codes = ("E308",)

    def check(self, plan: PlanFile):
        for shape, what in shapes(plan):
            if isinstance(shape, DiscShape) and shape.radius.value <= 0:
                yield Diagnostic("E308", f"the radius of {what} is {shape.radius.text}, not positive",
                                 shape.radius.span)
            if isinstance(shape, PointShape) and what.startswith("obstacle"):
                yield Diagnostic("E308", f"{what} is a point: an obstacle needs an area",
                                 shape.span, hint="give it a polygon, box or disc shape")
            if isinstance(shape, BoxShape) and (shape.low.x == shape.high.x or shape.low.y == shape.high.y):
                yield Diagnostic("E308", f"{what} is a box of zero width or height", shape.span,
                                 hint="give two opposite corners")


def _bad_point(p) -> bool:
    return not (isfinite(p.x) and isfinite(p.y))


def _shape_points(shape):
    if isinstance(shape, PolygonShape):
        return shape.points
    if isinstance(shape, BoxShape):
        return (shape.low, shape.high)
    if isinstance(shape, DiscShape):
        return (shape.center,)
    return (shape.point,)


def _non_finite(plan: PlanFile):
    """(text, span) of every number in the file that is not finite (a Point keeps floats, not
    Numbers: a bad coordinate is reported at its point)."""
    def numbers(*items):
        for n in items:
            if n is not None and not isfinite(n.value):
                yield n.text, n.span

    def shape(sh):
        if sh is None:
            return
        for p in _shape_points(sh):
            if _bad_point(p):
                yield "in this point", p.span
        if isinstance(sh, DiscShape):
            yield from numbers(sh.radius)

    for s in plan.scenes:
        yield from shape(s.bounds)
        for o in s.obstacles:
            yield from shape(o.shape)
        yield from numbers(s.friction, s.sensing_error,
                           s.friction_angle and s.friction_angle.number,
                           s.control_error and s.control_error.number)
    for t in plan.tasks:
        yield from shape(t.start)
        for g in t.goals:
            if isinstance(g, GoalEdge):
                for p in (g.a, g.b):
                    if _bad_point(p):
                        yield "in this point", p.span
            else:
                yield from shape(g.shape)
        if t.directions is not None:
            yield from numbers(t.directions.count, *(a.number for a in t.directions.angles))
        yield from numbers(t.max_steps, t.gripper_error and t.gripper_error.number)
    for p in plan.parts:
        yield from shape(p.polygon)
        if p.center is not None and _bad_point(p.center):
            yield "in this point", p.center.span


@rule
class FiniteNumbers(Rule):
    codes = ("E310",)

    def check(self, plan: PlanFile):
        for text, span in _non_finite(plan):
            what = f"{text[:20]}{'...' if len(text) > 20 else ''}"
            yield Diagnostic("E310", f"the number {what} is too large", span,
                             hint="numbers must fit a double (below about 1e308)")
