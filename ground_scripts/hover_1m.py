"""Seed 001 goal 1: take off to 1 m and hover there for two minutes, then land.

Goal: altitude RMS error <= 5 cm and horizontal RMS drift from the take-off
point <= 0.3 m over the hold (after a short settling time), then landed and
disarmed. Measured from the vehicle's own position estimate (telemetry).
"""

from __future__ import annotations

import math
import sys

from .common import Report, Vehicle, make_parser, positive_float, rms, run

ALTITUDE = 1.0  # m above home
ALTITUDE_RMS_LIMIT = 0.05  # m
DRIFT_RMS_LIMIT = 0.3  # m


def fly(vehicle: Vehicle, args, report: Report) -> None:
    vehicle.wait_healthy()
    ground = vehicle.take_off(ALTITUDE)
    vehicle.wait(args.settle)
    start = vehicle.time
    vehicle.log(f"holding {args.duration:g} s at {ALTITUDE:g} m")
    vehicle.wait(args.duration)
    hold = vehicle.samples_between(start)
    altitude_errors = [s.relative_alt - ALTITUDE for s in hold]
    drifts = [math.hypot(*s.offset_from(ground.lat, ground.lon)) for s in hold]
    report.info("hold", f"{hold[-1].time - hold[0].time:.1f} s, {len(hold)} position samples")
    report.measure("altitude RMS error", rms(altitude_errors), "m", at_most=ALTITUDE_RMS_LIMIT)
    report.measure("altitude max error", max(abs(e) for e in altitude_errors), "m")
    report.measure("horizontal RMS drift", rms(drifts), "m", at_most=DRIFT_RMS_LIMIT)
    report.measure("horizontal max drift", max(drifts), "m")
    landing = vehicle.land()
    report.measure("descent rate, last 0.5 m", landing.descent_rate, "m/s", at_most=0.5)
    report.check("landed and disarmed", not vehicle.armed)


def main(argv: list[str] | None = None) -> int:
    parser = make_parser("hover_1m", __doc__)
    parser.add_argument("--duration", type=positive_float, default=120.0, metavar="S",
                        help="seconds (vehicle time) of the hold that is measured (default 120)")
    parser.add_argument("--settle", type=positive_float, default=5.0, metavar="S",
                        help="seconds after the take-off before the measurement starts (default 5)")
    return run(parser, fly, argv)


if __name__ == "__main__":
    sys.exit(main())
