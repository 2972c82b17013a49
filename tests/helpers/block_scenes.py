"""Scenes shared by the reach-solver tests: six scattered triangles, the square hole (a
10-wide hole with its floor at y = 10 between two blocks), and goal regions in free space in
the mirror-symmetric scenes."""

from shapely.geometry import Polygon, box

from mplan.runtime.world import World
from tests.helpers.chamfer_scene import chamfer

CLUTTER = (
    ("a", ((20, 40), (35, 42), (26, 55))),
    ("b", ((55, 30), (70, 28), (62, 44))),
    ("c", ((40, 60), (52, 58), (47, 70))),
    ("d", ((70, 62), (85, 66), (76, 75))),
    ("e", ((10, 70), (22, 68), (15, 82))),
    ("f", ((38, 15), (48, 18), (41, 26))),
)

SQUARE = (("left", ((0, 0), (45, 0), (45, 30), (0, 30))),
          ("right", ((55, 0), (100, 0), (100, 30), (55, 30))),
          ("floor", ((45, 0), (55, 0), (55, 10), (45, 10))))


def symmetric_region_case(case: str, theta: float):
    """(world, goal region) of a mirror-symmetric scene (about x = 50): a box above the square
    hole's floor ("square"), a triangle on the chamfered hole's floor ("chamfer"), a triangle
    floating above the square hole ("floating")."""
    if case == "chamfer":
        return chamfer(theta=theta), Polygon([(44, 5), (56, 5), (50, 15)])
    goal = box(46, 12, 54, 20) if case == "square" else Polygon([(40, 50), (60, 50), (50, 60)])
    return World((0, 0, 100, 80), SQUARE, 0.1, theta, 0.0), goal
