"""Parse tree -> typed model. Structure only: every judgement about values is left to checks/.

The one thing decided here is what a statement means (e.g. `directions 24` is a count while
`directions 180 deg, 270 deg` is a list), because that is a question of form, not of value.
"""

from __future__ import annotations

import math

from lark import Token, Transformer, v_args

from .model import (
    Angle,
    BoxShape,
    Directions,
    DiscShape,
    GoalEdge,
    GoalRegion,
    Name,
    Number,
    Obstacle,
    Part,
    PlanFile,
    Point,
    PointShape,
    PolygonShape,
    Scene,
    Setting,
    Span,
    Task,
    Units,
)


class _Builder(Transformer):
    def __init__(self, path: str):
        super().__init__(visit_tokens=True)
        self.path = path

    def _span(self, meta) -> Span:
        if getattr(meta, "empty", True):
            return Span.unknown(self.path)
        return Span(self.path, meta.line, meta.column, meta.end_line, meta.end_column)

    def _tok_span(self, tok: Token) -> Span:
        return Span(self.path, tok.line, tok.column, tok.end_line, tok.end_column)

    def NAME(self, tok: Token) -> Name:  # noqa: N802 (Lark names terminal callbacks this way)
        return Name(str(tok), self._tok_span(tok))

    def ANGLE_UNIT(self, tok: Token) -> Token:  # noqa: N802
        return tok

    # ---- values ----
    @v_args(meta=True)
    def number(self, meta, children) -> Number:
        tok = children[0]
        return Number(float(tok), str(tok), self._span(meta))

    @v_args(meta=True)
    def angle(self, meta, children) -> Angle:
        number = children[0]
        unit = str(children[1]) if len(children) > 1 else None
        radians = math.radians(number.value) if unit in ("deg", None) else number.value
        return Angle(radians, unit, number, self._span(meta))

    @v_args(meta=True)
    def point(self, meta, children) -> Point:
        return Point(children[0].value, children[1].value, self._span(meta))

    @v_args(meta=True)
    def point_shape(self, meta, children):
        return PointShape(children[0], self._span(meta))

    @v_args(meta=True)
    def box_shape(self, meta, children):
        return BoxShape(children[0], children[1], self._span(meta))

    @v_args(meta=True)
    def polygon_shape(self, meta, children):
        return PolygonShape(tuple(children), self._span(meta))

    polygon_stmt = polygon_shape

    @v_args(meta=True)
    def disc_shape(self, meta, children):
        return DiscShape(children[0], children[1], self._span(meta))

    # ---- statements: (keyword, value, span) ----
    def _setting(keyword, index=0):  # noqa: N805 (a helper that makes callbacks)
        @v_args(meta=True)
        def callback(self, meta, children):
            return Setting(keyword, children[index] if children else None, self._span(meta))
        return callback

    bounds_stmt = _setting("bounds")
    friction_stmt = _setting("friction")
    friction_angle_stmt = _setting("friction angle")
    control_error_stmt = _setting("control error")
    sensing_error_stmt = _setting("sensing error")
    scene_ref_stmt = _setting("scene")
    start_stmt = _setting("start")
    max_steps_stmt = _setting("max steps")
    terminate_stmt = _setting("terminate")
    squeeze_stmt = _setting("squeeze")
    push_stmt = _setting("push")
    gripper_error_stmt = _setting("gripper error")
    center_stmt = _setting("center")

    @v_args(meta=True)
    def bounds_stmt(self, meta, children):  # noqa: F811 (a box with its own span)
        span = self._span(meta)
        return Setting("bounds", BoxShape(children[0], children[1], span), span)

    @v_args(meta=True)
    def obstacle_stmt(self, meta, children):
        span = self._span(meta)
        return Setting("obstacle", Obstacle(children[0], children[1], span), span)

    @v_args(meta=True)
    def goal_edge_stmt(self, meta, children):
        span = self._span(meta)
        return Setting("goal", GoalEdge(children[0], children[1], span), span)

    @v_args(meta=True)
    def goal_region_stmt(self, meta, children):
        span = self._span(meta)
        return Setting("goal", GoalRegion(children[0], span), span)

    @v_args(meta=True)
    def directions_stmt(self, meta, children):
        span = self._span(meta)
        if len(children) == 1 and children[0].unit is None:
            value = Directions(children[0].number, (), span)  # `directions 24`: a count
        else:
            value = Directions(None, tuple(children), span)
        return Setting("directions", value, span)

    # ---- declarations ----
    @v_args(meta=True)
    def units_decl(self, meta, children):
        return Units(children[0], self._span(meta))

    @v_args(meta=True)
    def scene_decl(self, meta, children):
        name, stmts = children[0], tuple(children[1:])
        first = first_values(stmts)
        friction = first.get("friction")
        return Scene(
            name=name,
            bounds=first.get("bounds"),
            obstacles=tuple(s.value for s in stmts if s.keyword == "obstacle"),
            friction=friction,
            friction_angle=first.get("friction angle"),
            control_error=first.get("control error"),
            sensing_error=first.get("sensing error"),
            statements=stmts,
            span=self._span(meta),
        )

    @v_args(meta=True)
    def task_decl(self, meta, children):
        name, stmts = children[0], tuple(children[1:])
        first = first_values(stmts)
        return Task(
            name=name,
            scene=first.get("scene"),
            start=first.get("start"),
            goals=tuple(s.value for s in stmts if s.keyword == "goal"),
            directions=first.get("directions"),
            max_steps=first.get("max steps"),
            terminate=first.get("terminate"),
            squeeze=first.get("squeeze"),
            push=first.get("push"),
            gripper_error=first.get("gripper error"),
            statements=stmts,
            span=self._span(meta),
        )

    @v_args(meta=True)
    def part_decl(self, meta, children):
        name, stmts = children[0], tuple(children[1:])
        polygons = [s for s in stmts if isinstance(s, PolygonShape)]
        settings = tuple(
            Setting("polygon", s, s.span) if isinstance(s, PolygonShape) else s for s in stmts
        )
        first = first_values(settings)
        return Part(
            name=name,
            polygon=polygons[0] if polygons else None,
            center=first.get("center"),
            statements=settings,
            span=self._span(meta),
        )

    def start(self, children):
        return children


def first_values(stmts) -> dict:
    """The value of the first statement of each keyword (repeats are reported by checks)."""
    out: dict = {}
    for s in stmts:
        if isinstance(s, Setting):
            out.setdefault(s.keyword, s.value)
    return out


def build(tree, path: str, broken_names: frozenset[str] = frozenset()) -> PlanFile:
    items = _Builder(path).transform(tree) if tree is not None else []
    units = [i for i in items if isinstance(i, Units)]
    return PlanFile(
        path=path,
        units=units[0] if units else None,
        scenes=tuple(i for i in items if isinstance(i, Scene)),
        tasks=tuple(i for i in items if isinstance(i, Task)),
        parts=tuple(i for i in items if isinstance(i, Part)),
        broken_names=broken_names,
    )
