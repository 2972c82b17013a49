"""examples/chamfered_hole.plan's reach task with every coordinate mapped p -> scale p + offset
(lengths, i.e. the sensing error, scaled), as .plan text, for the tests of extreme scales."""

OBSTACLES = (
    ("left", ((0, 0), (44, 0), (44, 20), (40, 30), (0, 30))),
    ("right", ((56, 0), (100, 0), (100, 30), (60, 30), (56, 20))),
    ("floor", ((44, 0), (56, 0), (56, 5), (44, 5))),
)


def chamfer_text(scale: float = 1.0, offset: float = 0.0, *, start=((30, 42), (70, 50)),
                 goal: str | None = None, sensing: float = 0.5, termination: str = "auto",
                 start_kind: str = "box") -> str:
    def pts(*ps):
        return " ".join(f"({float(x) * scale + offset!r}, {float(y) * scale + offset!r})"
                        for x, y in ps)

    obstacles = "\n".join(f"    obstacle {name} polygon {pts(*coords)}" for name, coords in OBSTACLES)
    goal_line = goal if goal is not None else f"goal edge {pts((44, 5), (56, 5))}"
    return f"""units mm
scene chamfered_hole {{
    bounds {pts((0, 0), (100, 80))}
{obstacles}
    friction 0.1
    control error 8 deg
    sensing error {sensing * scale!r}
}}
task insert {{
    scene chamfered_hole
    start {start_kind} {pts(*start)}
    {goal_line}
    directions 24
    max steps 3
    terminate {termination}
}}
"""


def box_text(x0, y0, x1, y1, scale: float = 1.0, offset: float = 0.0) -> str:
    return (f"box ({x0 * scale + offset!r}, {y0 * scale + offset!r}) "
            f"({x1 * scale + offset!r}, {y1 * scale + offset!r})")
