"""Fly circles with MAVSDK's do_orbit (MAV_CMD_DO_ORBIT), measure them, land.

Takes off to --altitude, orbits the take-off point at --radius and --speed
for --laps laps (positive radius clockwise seen from above, as MAVSDK and
PX4 define it), then lands. Measured once the entry is over (2 s within 5 %
of the radius, 10 % of the speed and 5 cm of the altitude):
radial RMS error, altitude, mean speed and the angle swept. Goal: radial
RMS error <= --radial-limit (default 5 % of the radius), altitude within
0.1 m of --altitude, mean speed within 10 % of --speed, the laps flown in
the commanded direction, landed and disarmed.
"""

from __future__ import annotations

import itertools
import math
import sys
from dataclasses import dataclass

from mavsdk.plugins.action import OrbitYawBehavior

from .common import Report, Vehicle, make_parser, positive_float, rms, run

YAW_BEHAVIOURS = {b.name.lower(): b for b in OrbitYawBehavior}
SETTLE = 5.0  # s of hover after the take-off, so its altitude overshoot is gone before the circle
ENTRY_STEADY = 2.0  # s on the circle, at speed and altitude, before the measurement starts


@dataclass(frozen=True, slots=True)
class Circle:
    radius: float  # m; positive clockwise seen from above
    speed: float  # m/s tangential
    altitude: float  # m above home
    laps: float
    yaw_behavior: OrbitYawBehavior
    radial_limit: float  # m, RMS radial error allowed


def fly_circle(vehicle: Vehicle, circle: Circle, report: Report) -> None:
    """Take off, orbit the take-off point as `circle` says, measure, land."""
    vehicle.wait_healthy()
    vehicle.take_off(circle.altitude)
    vehicle.wait(SETTLE)
    centre = vehicle.latest
    home_amsl = vehicle.home.absolute_altitude_m
    r = abs(circle.radius)
    vehicle.call("do_orbit", vehicle.action.do_orbit, circle.radius, circle.speed, circle.yaw_behavior,
                 centre.lat, centre.lon, home_amsl + circle.altitude)
    vehicle.log(f"orbit r={circle.radius:g} m at {circle.speed:g} m/s round {centre.lat:.7f}, {centre.lon:.7f}")

    steady_since = [math.inf]  # vehicle time since when the entry looks over

    def entered() -> bool:
        s = vehicle.latest
        steady = (abs(s.distance_to(centre.lat, centre.lon) - r) < 0.05 * r
                  and abs(s.horizontal_speed - circle.speed) < 0.1 * circle.speed
                  and abs(s.relative_alt - circle.altitude) < 0.05)
        steady_since[0] = min(steady_since[0], s.time) if steady else math.inf
        return s.time - steady_since[0] >= ENTRY_STEADY
    vehicle.wait_until(entered, 30.0 + 4.0 * r / circle.speed, "steady on the circle, at speed and altitude")
    start = vehicle.time
    lap_time = 2.0 * math.pi * r / circle.speed
    vehicle.log(f"on the circle (mode {vehicle.flight_mode.name}); measuring {circle.laps:g} laps "
                f"({circle.laps * lap_time:.0f} s)")
    vehicle.wait(circle.laps * lap_time)
    flown = vehicle.samples_between(start)
    offsets = [s.offset_from(centre.lat, centre.lon) for s in flown]
    radial = [math.hypot(n, e) - r for n, e in offsets]
    heights = [s.relative_alt for s in flown]
    bearings = [math.atan2(e, n) for n, e in offsets]
    swept = sum(math.remainder(b - a, 2.0 * math.pi) for a, b in itertools.pairwise(bearings))
    laps_flown = math.degrees(swept) / 360.0  # positive = clockwise seen from above (north -> east)
    report.info("measured", f"{flown[-1].time - flown[0].time:.1f} s, {len(flown)} position samples")
    report.measure("radial RMS error", rms(radial), "m", at_most=circle.radial_limit)
    report.measure("radial max error", max(abs(x) for x in radial), "m")
    report.measure("altitude min", min(heights), "m", at_least=circle.altitude - 0.1)
    report.measure("altitude max", max(heights), "m", at_most=circle.altitude + 0.1)
    report.measure("mean speed", sum(s.horizontal_speed for s in flown) / len(flown), "m/s",
                   at_least=0.9 * circle.speed, at_most=1.1 * circle.speed)
    report.measure("laps flown (+ clockwise)", laps_flown * math.copysign(1.0, circle.radius), "",
                   at_least=0.95 * circle.laps, digits=2)
    landing = vehicle.land()
    report.measure("descent rate, last 0.5 m", landing.descent_rate, "m/s", at_most=0.5)
    report.check("landed and disarmed", not vehicle.armed)


def _validate(args) -> str | None:
    if args.radius == 0 or not math.isfinite(args.radius):
        return "--radius must be a finite non-zero number of metres"
    return None


def main(argv: list[str] | None = None) -> int:
    parser = make_parser("orbit", __doc__)
    parser.add_argument("--radius", type=float, default=5.0, metavar="M",
                        help="orbit radius, m; negative = counter-clockwise (default 5)")
    parser.add_argument("--speed", type=positive_float, default=2.0, metavar="M/S",
                        help="tangential speed (default 2)")
    parser.add_argument("--laps", type=positive_float, default=1.0, help="laps to measure (default 1)")
    parser.add_argument("--altitude", type=positive_float, default=5.0, metavar="M",
                        help="height above home (default 5)")
    parser.add_argument("--yaw-behavior", choices=sorted(YAW_BEHAVIOURS), default="hold_front_to_circle_center",
                        help="where the nose points (default hold_front_to_circle_center)")
    parser.add_argument("--radial-limit", type=positive_float, metavar="M",
                        help="radial RMS error allowed (default 5 %% of the radius)")

    def fly(vehicle, args, report):
        limit = args.radial_limit if args.radial_limit is not None else 0.05 * abs(args.radius)
        fly_circle(vehicle, Circle(args.radius, args.speed, args.altitude, args.laps,
                                   YAW_BEHAVIOURS[args.yaw_behavior], limit), report)
    return run(parser, fly, argv, _validate)


if __name__ == "__main__":
    sys.exit(main())
