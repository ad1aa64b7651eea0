"""Return to launch: climb to the return altitude, fly home, land."""

from __future__ import annotations

import math

from ..control.position import TrajectorySetpoint
from .land import Land, LandSpeeds
from .state import NavState
from .trajectory import StraightLine


class ReturnToLaunch:
    def __init__(self, s: NavState, return_alt: float, cruise: float, climb: float, accel: float,
                 speeds: LandSpeeds):
        self.cruise, self.accel, self.speeds = cruise, accel, speeds
        self.return_z = min(s.position[2], s.home[2] - return_alt)  # NED: higher is more negative
        self.phase = "climb"
        self._yaw = s.yaw
        self._line = StraightLine(s.position, (s.position[0], s.position[1], self.return_z), climb, accel)
        self._land: Land | None = None
        if s.distance_xy(s.home) < 1.0:  # already home: just land
            self.phase = "land"
            self._land = Land(s, speeds, cruise, accel)

    def update(self, s: NavState, dt: float) -> TrajectorySetpoint:
        if self.phase == "climb" and self._line.done:
            self.phase = "return"
            goal = (s.home[0], s.home[1], self.return_z)
            self._yaw = math.atan2(goal[1] - s.position[1], goal[0] - s.position[0])
            self._line = StraightLine(self._line.goal, goal, self.cruise, self.accel)
        if self.phase == "return" and self._line.done and s.distance_xy(s.home) < 1.0:
            self.phase = "land"
            self._land = Land(s, self.speeds, self.cruise, self.accel, target=s.home, yaw=self._yaw)
        if self._land is not None:
            return self._land.update(s, dt)
        return self._line.setpoint(dt, self._yaw)
