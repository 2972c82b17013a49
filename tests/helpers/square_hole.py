"""The square hole of issue 9: a 10-wide hole with a floor between two blocks, as .plan text.

`left` box (0,0)-(45,30), `right` box (55,0)-(100,30), `floor` box (45,0)-(55,10), friction
0.1, one reach task from (50, 50) straight down (270 deg, one motion).
"""

from __future__ import annotations


def square_hole_plan(*, scene: str = "square", task: str = "t", height: float = 80,
                     goal: str = "goal edge (45, 10) (55, 10)", scene_extra: str = "",
                     units: bool = True) -> str:
    extra = f"    {scene_extra}\n" if scene_extra else ""
    return (f"{'units mm' + chr(10) if units else ''}"
            f"scene {scene} {{\n"
            f"    bounds (0, 0) (100, {height:g})\n"
            "    obstacle left box (0, 0) (45, 30)\n"
            "    obstacle right box (55, 0) (100, 30)\n"
            "    obstacle floor box (45, 0) (55, 10)\n"
            "    friction 0.1\n"
            f"{extra}"
            "}\n"
            f"task {task} {{\n"
            f"    scene {scene}\n"
            "    start point (50, 50)\n"
            f"    {goal}\n"
            "    directions 270 deg\n"
            "    max steps 1\n"
            "}\n")
