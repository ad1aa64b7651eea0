"""Seed 001 goal 2: a circle of 2 m radius at 1 m altitude at 1 m/s, flown with do_orbit.

Takes off to 1 m, orbits the take-off point (MAV_CMD_DO_ORBIT, clockwise,
nose to the centre), measures --laps laps once on the circle, lands. Goal:
radial RMS error <= 10 cm, altitude within 0.9..1.1 m, mean speed within
10 % of 1 m/s, landed and disarmed. Measured from the vehicle's own position
estimate (telemetry).
"""

from __future__ import annotations

import sys

from mavsdk.plugins.action import OrbitYawBehavior

from .common import make_parser, positive_float, run
from .orbit import Circle, fly_circle

RADIUS, SPEED, ALTITUDE, RADIAL_RMS_LIMIT = 2.0, 1.0, 1.0, 0.10  # m, m/s, m, m


def main(argv: list[str] | None = None) -> int:
    parser = make_parser("circle_2m", __doc__)
    parser.add_argument("--laps", type=positive_float, default=1.0, help="laps to measure (default 1)")

    def fly(vehicle, args, report):
        fly_circle(vehicle, Circle(RADIUS, SPEED, ALTITUDE, args.laps, OrbitYawBehavior.HOLD_FRONT_TO_CIRCLE_CENTER,
                                   RADIAL_RMS_LIMIT), report)
    return run(parser, fly, argv)


if __name__ == "__main__":
    sys.exit(main())
