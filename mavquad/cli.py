"""The `mavquad` command line."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .plant.frame import DEFAULT_FRAME, FrameError, load_frame


def _cmd_linearize(args) -> int:
    from .analysis.linearize import report

    print(report(load_frame(args.frame)))
    return 0


def _cmd_bench(args) -> int:
    from .bench import run_benchmarks

    run_benchmarks(load_frame(args.frame), seconds=args.seconds)
    return 0


def _cmd_frame(args) -> int:
    from .analysis.trim import hover_trim, thrust_to_weight

    frame = load_frame(args.frame)
    hover = hover_trim(frame, soc=1.0)
    print(f"{frame.name}: {frame.frame.description}")
    print(f"  mass {frame.body.mass} kg, layout {frame.frame.layout}, arm {frame.body.arm_length} m")
    print(f"  hover (full battery): rotor {hover.rotor_speed:.1f} rad/s, motor {hover.motor_speed:.1f} rad/s, "
          f"throttle {100 * hover.duty:.1f} %, PWM {hover.pwm:.0f} us, {hover.battery_current:.2f} A")
    print(f"  thrust-to-weight {thrust_to_weight(frame):.2f}")
    return 0


def _cmd_plot(args) -> int:
    from .flightlog import FlightLog
    from .plot import plot_log

    try:
        log = FlightLog.load(args.log)
    except (OSError, ValueError, KeyError) as exc:
        print(f"mavquad: cannot read flight log {args.log}: {exc}", file=sys.stderr)
        return 2
    out = args.out or str(Path(args.log).with_suffix(".png"))
    print(plot_log(log, Path(out), Path(args.log).stem))
    return 0


def _cmd_goals(args) -> int:
    from . import goals
    from .plot import plot_log

    out = Path(args.out)
    flights = [
        ("goal1_hover_1m", lambda: goals.hover_1m(duration=args.hover_seconds)),
        ("goal2_circle_2m_orbit", goals.circle_2m_orbit),
        ("goal2_circle_2m_mission", goals.circle_2m_mission),
        ("goal3_manoeuvre", goals.manoeuvre),
    ]
    for name, fly in flights:
        sim, result = fly()
        sim.log.save(out / f"{name}.npz")
        png = plot_log(sim.log, out / f"{name}.png", name)
        print(f"{name}: {result}  -> {png}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="mavquad", description="A Python SITL quadcopter that speaks MAVLink.")
    sub = parser.add_subparsers(dest="command", required=True)

    def with_frame(p):
        p.add_argument("--frame", default=DEFAULT_FRAME, help="built-in frame name or frame file (TOML)")
        return p

    with_frame(sub.add_parser("linearize", help="print A, B, ranks and an LQR gain about hover")).set_defaults(
        func=_cmd_linearize)
    bench = with_frame(sub.add_parser("bench", help="print the simulator's speed"))
    bench.add_argument("--seconds", type=float, default=20.0, help="simulated seconds per measurement")
    bench.set_defaults(func=_cmd_bench)
    with_frame(sub.add_parser("frame", help="show a frame's operating point")).set_defaults(func=_cmd_frame)
    plot = sub.add_parser("plot", help="draw a flight log's path, altitude and attitude as PNG")
    plot.add_argument("log", help="flight log (.npz) written by a simulation")
    plot.add_argument("--out", help="PNG file (default: the log's name with .png)")
    plot.set_defaults(func=_cmd_plot)
    goals = sub.add_parser("goals", help="fly seed 001's three flight goals in-process; write logs and plots")
    goals.add_argument("--out", default="out/goals", help="folder for the logs and plots")
    goals.add_argument("--hover-seconds", type=float, default=120.0, help="length of the goal-1 hover")
    goals.set_defaults(func=_cmd_goals)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except FrameError as exc:
        print(f"mavquad: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
