"""Take-off: climb straight up from where the vehicle stands to a target altitude."""

from __future__ import annotations

from ..control.position import TrajectorySetpoint
from .state import NavState
from .trajectory import StraightLine


class Takeoff:
    def __init__(self, s: NavState, target_z: float, climb_speed: float, accel: float, yaw: float):
        start = s.position if not s.landed else (s.position[0], s.position[1], min(s.position[2], s.home[2]))
        self.target = (s.position[0], s.position[1], target_z)
        self._line = StraightLine(start, self.target, climb_speed, accel)
        self._yaw = yaw
        self.done = False

    def update(self, s: NavState, dt: float, acceptance: float = 0.1) -> TrajectorySetpoint:
        sp = self._line.setpoint(dt, self._yaw)
        if self._line.done and abs(s.position[2] - self.target[2]) < acceptance:
            self.done = True
        return sp
