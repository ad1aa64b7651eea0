"""The setpoints the navigator hands to control, one dataclass per entry point of the cascade.

TrajectorySetpoint enters at the position controller, AttitudeSetpoint at the
attitude controller, RatesSetpoint at the rate controller. NED world, FRD body.
"""

from __future__ import annotations

from dataclasses import dataclass

from .control.position import TrajectorySetpoint

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


@dataclass(frozen=True, slots=True)
class AttitudeSetpoint:
    attitude: Quat  # body -> world
    thrust: float  # normalised collective, 0..1
    yawspeed: float = 0.0  # rad/s feed-forward


@dataclass(frozen=True, slots=True)
class RatesSetpoint:
    rates: Vec3  # rad/s, body FRD
    thrust: float  # normalised collective, 0..1


Setpoint = TrajectorySetpoint | AttitudeSetpoint | RatesSetpoint

__all__ = ["AttitudeSetpoint", "RatesSetpoint", "Setpoint", "TrajectorySetpoint"]
