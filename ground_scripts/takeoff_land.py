"""Take off, hold, land: the basic MAVSDK Action flight.

Arms, takes off to --altitude (default: the vehicle's own MIS_TAKEOFF_ALT,
read with get_takeoff_altitude), holds --hold seconds, lands where it is and
waits for the auto-disarm. Goal: altitude RMS error over the hold <= 0.1 m,
overshoot <= 0.3 m, touchdown within 0.5 m of the take-off point at no more
than 0.5 m/s, landed and disarmed. Measured from the vehicle's own estimate
(telemetry).
"""

from __future__ import annotations

import sys

from .common import Report, Vehicle, make_parser, positive_float, rms, run


def fly(vehicle: Vehicle, args, report: Report) -> None:
    vehicle.wait_healthy()
    altitude = args.altitude
    if altitude is None:
        altitude = vehicle.call("get_takeoff_altitude", vehicle.action.get_takeoff_altitude)
        vehicle.log(f"vehicle's take-off altitude (MIS_TAKEOFF_ALT): {altitude:g} m")
    report.info("take-off altitude", f"{altitude:g} m")
    ground = vehicle.take_off(altitude)
    report.measure("climb time", vehicle.time - ground.time, "s", digits=1)
    start = vehicle.time
    vehicle.wait(args.hold)
    climb_and_hold = vehicle.samples_between(ground.time)
    hold = vehicle.samples_between(start)
    report.measure("altitude RMS error in the hold", rms([s.relative_alt - altitude for s in hold]), "m",
                   at_most=0.1)
    report.measure("overshoot", max(s.relative_alt for s in climb_and_hold) - altitude, "m", at_most=0.3)
    landing = vehicle.land()
    report.measure("landing miss from the take-off point", landing.final.distance_to(ground.lat, ground.lon), "m",
                   at_most=0.5)
    report.measure("descent rate, last 0.5 m", landing.descent_rate, "m/s", at_most=0.5)
    report.check("landed and disarmed", not vehicle.armed)


def _validate(args) -> str | None:
    if args.altitude is not None and not 0.5 <= args.altitude <= 100.0:
        return "--altitude must be between 0.5 and 100 m"
    return None


def main(argv: list[str] | None = None) -> int:
    parser = make_parser("takeoff_land", __doc__)
    parser.add_argument("--altitude", type=positive_float, metavar="M",
                        help="take-off height above home (default: the vehicle's MIS_TAKEOFF_ALT)")
    parser.add_argument("--hold", type=positive_float, default=5.0, metavar="S",
                        help="seconds (vehicle time) to hold before landing (default 5)")
    return run(parser, fly, argv, _validate)


if __name__ == "__main__":
    sys.exit(main())
