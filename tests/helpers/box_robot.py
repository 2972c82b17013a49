"""A test robot with its own physics (not the Simulator), shared by the runtime tests."""

import math

from mplan.runtime import Reading


class BoxRobot:
    """A point in the box [0, 10]^2 moving exactly along the command, clamped to the walls.

    Clamping each coordinate is exactly frictionless sliding on axis-aligned walls.
    `noise(position) -> offset` gives the sensing error (norm <= epsilon).
    """

    def __init__(self, position, noise=lambda p: (0.0, 0.0), size=10.0):
        self.position = position
        self.noise = noise
        self.size = size
        self.moves = 0
        self.log = []

    def move(self, direction, duration):
        x, y = self.position
        nx = min(max(x + duration * math.cos(direction), 0.0), self.size)
        ny = min(max(y + duration * math.sin(direction), 0.0), self.size)
        moved = math.hypot(nx - x, ny - y) > 1e-12
        self.position = (nx, ny)
        self.moves += 1
        dx, dy = self.noise(self.position)
        reading = Reading((nx + dx, ny + dy), moved)
        self.log.append((self.position, reading))
        return reading

    def squeeze(self, angle):  # pragma: no cover
        raise AssertionError("no part")
