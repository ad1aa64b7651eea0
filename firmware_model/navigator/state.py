"""What every navigator mode sees of the vehicle in one cycle."""

from __future__ import annotations

import math
from dataclasses import dataclass

Vec3 = tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class NavState:
    time: float  # s
    position: Vec3  # m, local NED (estimator origin)
    velocity: Vec3  # m/s, NED
    yaw: float  # rad
    landed: bool
    home: Vec3  # m, local NED of the home point

    @property
    def height(self) -> float:
        """Height above home (m, positive up)."""
        return self.home[2] - self.position[2]

    def distance_xy(self, target: Vec3) -> float:
        return math.hypot(target[0] - self.position[0], target[1] - self.position[1])
