"""The robot protocol the interpreter drives: generated programs talk only to this.

Angles are radians, CCW from +x; the robot moves at unit speed in free space.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable


@dataclass(frozen=True)
class Reading:
    position: tuple[float, float]  # sensed position: true position plus an error of norm <= sensing error
    moving: bool  # True if the robot moved during the last interval


@runtime_checkable
class Robot(Protocol):
    def move(self, direction: float, duration: float) -> Reading:
        """Command direction `direction` for `duration` (compliant motion), then sense."""
        ...

    def squeeze(self, angle: float) -> None:
        """Close a parallel-jaw gripper along `angle` (world frame) on the part."""
        ...


@runtime_checkable
class PushingRobot(Robot, Protocol):
    """Optional extension: robots that can also push the part along a direction."""

    def push(self, angle: float) -> None: ...


__all__ = ["PushingRobot", "Reading", "Robot"]
