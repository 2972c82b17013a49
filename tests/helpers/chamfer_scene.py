"""The chamfered hole of examples/chamfered_hole.plan as solver input, shared by the tests."""

import math

from shapely.geometry import LineString, box

from mplan.runtime.world import World

DEG = math.pi / 180
DIRS = [2 * math.pi * k / 24 for k in range(24)]  # `directions 24`
CHAMFER = (
    ("left", ((0, 0), (44, 0), (44, 20), (40, 30), (0, 30))),
    ("right", ((56, 0), (100, 0), (100, 30), (60, 30), (56, 20))),
    ("floor", ((44, 0), (56, 0), (56, 5), (44, 5))),
)
GOAL = LineString([(44, 5), (56, 5)])
START = box(30, 42, 70, 50)


def chamfer(mu=0.1, theta=8 * DEG, eps=0.5) -> World:
    return World((0, 0, 100, 80), CHAMFER, mu, theta, eps)
