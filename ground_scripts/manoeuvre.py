"""Seed 001 goal 3: take off to 1 m, move 5 m, turn 90 degrees, land.

Takes off to 1 m, flies to the point --distance m away along --bearing
(default: straight ahead) at 1 m with goto_location (DO_REPOSITION), then
turns 90 degrees right on the spot (a second goto to the same point with the
new yaw), then lands. Goal: the point reached within 0.3 m, the heading
within 2 degrees of the turn, touchdown within 0.5 m of the point at no more
than 0.5 m/s, landed and disarmed. Measured from the vehicle's own estimate
(telemetry).
"""

from __future__ import annotations

import math
import sys

from .common import Report, Vehicle, angle_diff_deg, make_parser, offset_to_latlon, positive_float, run

ALTITUDE = 1.0  # m above home
TURN = 90.0  # deg, clockwise seen from above
POSITION_LIMIT = 0.3  # m
YAW_LIMIT = 2.0  # deg
LANDING_MISS_LIMIT = 0.5  # m
DESCENT_LIMIT = 0.5  # m/s


def fly(vehicle: Vehicle, args, report: Report) -> None:
    vehicle.wait_healthy()
    ground = vehicle.take_off(ALTITUDE)
    heading = vehicle.latest.yaw
    bearing = heading if args.bearing is None else args.bearing
    lat, lon = offset_to_latlon(ground.lat, ground.lon, args.distance * math.cos(math.radians(bearing)),
                                args.distance * math.sin(math.radians(bearing)))
    amsl = vehicle.home.absolute_altitude_m + ALTITUDE
    move_start = vehicle.time
    vehicle.call("goto_location", vehicle.action.goto_location, lat, lon, amsl, heading)
    vehicle.log(f"going {args.distance:g} m on bearing {bearing:.1f} deg")

    def arrived() -> bool:
        s = vehicle.latest
        return s.distance_to(lat, lon) < 0.2 and s.horizontal_speed < 0.1
    vehicle.wait_until(arrived, 20.0 + 4.0 * args.distance, "arrival at the goto point")
    report.measure("move time", vehicle.time - move_start, "s", digits=1)
    move = vehicle.samples_between(move_start)
    report.measure("altitude error during the move (max)", max(abs(s.relative_alt - ALTITUDE) for s in move), "m")
    vehicle.wait(2.0)
    settled = vehicle.samples_between(vehicle.time - 1.0)
    report.measure("position error at the point", max(s.distance_to(lat, lon) for s in settled), "m",
                   at_most=POSITION_LIMIT)

    target_yaw = angle_diff_deg(heading + TURN, 0.0)
    turn_start = vehicle.time
    vehicle.call("goto_location (turn)", vehicle.action.goto_location, lat, lon, amsl, target_yaw)
    vehicle.log(f"turning to {target_yaw:.1f} deg")
    vehicle.wait_until(lambda: abs(angle_diff_deg(vehicle.latest.yaw, target_yaw)) < YAW_LIMIT / 2, 30.0,
                       f"heading {target_yaw:.1f} deg")
    report.measure("turn time", vehicle.time - turn_start, "s", digits=1)
    vehicle.wait(2.0)
    settled = vehicle.samples_between(vehicle.time - 1.0)
    report.measure("heading error after the turn", max(abs(angle_diff_deg(s.yaw, target_yaw)) for s in settled),
                   "deg", at_most=YAW_LIMIT, digits=2)
    report.measure("position error after the turn", max(s.distance_to(lat, lon) for s in settled), "m",
                   at_most=POSITION_LIMIT)

    landing = vehicle.land()
    report.measure("landing miss from the point", landing.final.distance_to(lat, lon), "m",
                   at_most=LANDING_MISS_LIMIT)
    report.measure("descent rate, last 0.5 m", landing.descent_rate, "m/s", at_most=DESCENT_LIMIT)
    report.check("landed and disarmed", not vehicle.armed)


def _validate(args) -> str | None:
    if args.bearing is not None and not math.isfinite(args.bearing):
        return "--bearing must be a finite number of degrees"
    return None


def main(argv: list[str] | None = None) -> int:
    parser = make_parser("manoeuvre", __doc__)
    parser.add_argument("--distance", type=positive_float, default=5.0, metavar="M",
                        help="how far to move (default 5)")
    parser.add_argument("--bearing", type=float, metavar="DEG",
                        help="direction of the move, degrees from north (default: the heading after take-off)")
    return run(parser, fly, argv, _validate)


if __name__ == "__main__":
    sys.exit(main())
