"""What every ground script shares: arguments, connecting, telemetry recording, bounded waits, the report.

Clocks. "Vehicle time" is the vehicle's own clock, the timestamp of its
ATTITUDE messages (simulated time for mavquad), so durations and flight
timeouts mean the same at any --speedup. Every wait is also bounded on the
wall clock: it fails when telemetry stops for STALL_S, and after
WALL_PER_VEHICLE_S x its timeout + WALL_SLACK_S (so a vehicle running at
least half real time is never cut short), so a dead vehicle cannot hang a
script.

Positions are what the vehicle reports, i.e. its own estimate, not ground
truth: GLOBAL_POSITION_INT (MAVSDK telemetry.position and velocity_ned) and
ATTITUDE (yaw). Horizontal positions become metres north/east of a reference
point on a local flat earth with WGS-84 radii (well under a millimetre off
over the hundred metres these flights span).
"""

from __future__ import annotations

import argparse
import math
import queue
import sys
import threading
import re
import socket
import time
from dataclasses import dataclass
from collections.abc import Callable

from mavsdk import ComponentType, Configuration, ConnectionResult, LogLevel, Mavsdk, MavsdkError, log_subscribe
from mavsdk.plugins.action import Action
from mavsdk.plugins.telemetry import FlightMode, LandedState, Telemetry

DEFAULT_CONNECT = "udpin://0.0.0.0:14540"
EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2
STALL_S = 5.0  # s wall without telemetry: the vehicle is gone
WALL_PER_VEHICLE_S = 2.0  # wall seconds allowed per vehicle second of a timeout
WALL_SLACK_S = 10.0  # s wall added to every wall-clock bound
POLL_S = 0.01  # s wall between checks of a wait condition

_WGS84_A = 6378137.0  # m, equatorial radius
_WGS84_E2 = 6.69437999014e-3  # first eccentricity squared


class FlightFailed(Exception):
    """The flight cannot meet its goal (vehicle unreachable, refused a command, timed out); the text says why."""


class UsageError(Exception):
    """A bad argument found after parsing (e.g. a connection URL MAVSDK rejects); exit status 2."""


def _radii(lat_deg: float) -> tuple[float, float]:
    """Metres per radian of latitude and of longitude at this latitude."""
    s = math.sin(math.radians(lat_deg))
    w = 1.0 - _WGS84_E2 * s * s
    meridian = _WGS84_A * (1.0 - _WGS84_E2) / w ** 1.5
    normal = _WGS84_A / math.sqrt(w)
    return meridian, normal * math.cos(math.radians(lat_deg))


def offset_to_latlon(lat0: float, lon0: float, north: float, east: float) -> tuple[float, float]:
    """Point `north`, `east` metres from (lat0, lon0) deg -> (lat, lon) deg."""
    m_lat, m_lon = _radii(lat0)
    return lat0 + math.degrees(north / m_lat), lon0 + math.degrees(east / m_lon)


def latlon_to_offset(lat0: float, lon0: float, lat: float, lon: float) -> tuple[float, float]:
    """(lat, lon) deg -> metres (north, east) from (lat0, lon0)."""
    m_lat, m_lon = _radii(lat0)
    return math.radians(lat - lat0) * m_lat, math.radians(lon - lon0) * m_lon


def rms(values: list[float]) -> float:
    return math.sqrt(sum(v * v for v in values) / len(values)) if values else math.nan


def angle_diff_deg(a: float, b: float) -> float:
    """a - b wrapped to [-180, 180)."""
    return (a - b + 180.0) % 360.0 - 180.0


@dataclass(frozen=True, slots=True)
class Sample:
    """One GLOBAL_POSITION_INT as MAVSDK reports it, stamped with the vehicle clock."""

    time: float  # s, vehicle clock (latest ATTITUDE time_boot_ms)
    lat: float  # deg
    lon: float  # deg
    relative_alt: float  # m above home
    absolute_alt: float  # m AMSL
    v_north: float  # m/s, NED
    v_east: float  # m/s, NED
    v_down: float  # m/s, NED
    yaw: float  # deg, heading from ATTITUDE, (-180, 180]

    def offset_from(self, lat0: float, lon0: float) -> tuple[float, float]:
        """Metres (north, east) of this sample from (lat0, lon0)."""
        return latlon_to_offset(lat0, lon0, self.lat, self.lon)

    def distance_to(self, lat: float, lon: float) -> float:
        """Horizontal metres to (lat, lon)."""
        n, e = latlon_to_offset(lat, lon, self.lat, self.lon)
        return math.hypot(n, e)

    @property
    def horizontal_speed(self) -> float:
        return math.hypot(self.v_north, self.v_east)


@dataclass(frozen=True, slots=True)
class Landing:
    touchdown_time: float  # s, vehicle clock, landed state first ON_GROUND
    descent_rate: float  # m/s, fastest descent over the last 0.5 m before touchdown (NaN if no sample there)
    final: Sample  # the position once disarmed


def resolve_host(url: str) -> str:
    """MAVSDK wants an IP address; in a container network the vehicle has a name (e.g. `vehicle`)."""
    match = re.match(r"^(udpout|tcpout)://([^:/]+):(\d+)$", url)
    if not match or re.match(r"^[0-9.]+$", match.group(2)):
        return url
    try:
        address = socket.gethostbyname(match.group(2))
    except OSError as exc:
        raise FlightFailed(f"cannot resolve {match.group(2)!r}: {exc}") from None
    return f"{match.group(1)}://{address}:{match.group(3)}"


class Vehicle:
    """One autopilot reached through MAVSDK: Action and Telemetry plugins, recorded telemetry, bounded waits.

    MAVSDK calls the subscriptions on its own thread; they only store values
    and queue events, which the waits print on the caller's thread.
    """

    def __init__(self, mavsdk: Mavsdk, system):
        self._mavsdk, self.system = mavsdk, system
        self.action = Action(system)
        self.telemetry = Telemetry(system)
        self._lock = threading.Lock()
        self._events: queue.SimpleQueue[tuple[float, str]] = queue.SimpleQueue()
        self._samples: list[Sample] = []
        self._time = math.nan
        self._yaw = math.nan
        self._velocity = (math.nan, math.nan, math.nan)
        self._last_wall = time.monotonic()
        self.armed = False
        self.in_air = False
        self.landed_state = LandedState.UNKNOWN
        self.flight_mode = FlightMode.UNKNOWN
        self.mode_history: list[tuple[float, FlightMode]] = []  # (vehicle time, mode) at each change
        self.health = None  # latest telemetry Health
        self.home = None  # latest telemetry HomePosition
        self.last_status_text = ""
        t = self.telemetry
        t.subscribe_attitude_euler(self._on_attitude)
        t.subscribe_velocity_ned(self._on_velocity)
        t.subscribe_position(self._on_position)
        t.subscribe_flight_mode(self._on_flight_mode)
        t.subscribe_armed(self._on_armed)
        t.subscribe_in_air(self._on_in_air)
        t.subscribe_landed_state(self._on_landed_state)
        t.subscribe_health(self._on_health)
        t.subscribe_home(self._on_home)
        t.subscribe_status_text(self._on_status_text)

    # -- connecting ------------------------------------------------------------------
    @classmethod
    def connect(cls, url: str, timeout: float, verbose: bool = False) -> Vehicle:
        """Listen or connect on `url`, wait up to `timeout` s (wall) for an autopilot and its first telemetry."""
        if not verbose:
            log_subscribe(lambda level, message, file, line: level < LogLevel.WARN)  # True = swallowed
        url = resolve_host(url)
        mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        result = mavsdk.add_any_connection(url)
        if result == ConnectionResult.CONNECTION_URL_INVALID:
            mavsdk.destroy()
            raise UsageError(f"--connect: MAVSDK does not understand {url!r} (e.g. udpin://0.0.0.0:14540, "
                             "udpout://127.0.0.1:14580, tcpout://127.0.0.1:5760)")
        if result != ConnectionResult.SUCCESS:
            mavsdk.destroy()
            raise FlightFailed(f"cannot open {url}: {result.name}")
        system = mavsdk.first_autopilot(timeout)
        if system is None:
            mavsdk.destroy()
            raise FlightFailed(f"no autopilot heard on {url} within {timeout:g} s: is the vehicle running and "
                               "sending to this address?")
        vehicle = cls(mavsdk, system)
        deadline = time.monotonic() + timeout
        while not vehicle._samples:
            if time.monotonic() > deadline:
                vehicle.close()
                raise FlightFailed(f"an autopilot answered on {url} but sent no ATTITUDE and GLOBAL_POSITION_INT "
                                   f"within {timeout:g} s")
            time.sleep(POLL_S)
        vehicle.log(f"connected to system {system.get_system_id()} on {url}")
        return vehicle

    def close(self) -> None:
        self.print_events()
        self._mavsdk.destroy()

    # -- subscriptions (MAVSDK's thread) ---------------------------------------------------
    def note(self, text: str) -> None:
        """Queue a line for printing by the caller's thread (safe from any thread)."""
        self._events.put((self._time, text))

    def _on_attitude(self, a, _ud) -> None:
        self._time = a.timestamp_us * 1e-6
        self._yaw = a.yaw_deg
        self._last_wall = time.monotonic()

    def _on_velocity(self, v, _ud) -> None:
        self._velocity = (v.north_m_s, v.east_m_s, v.down_m_s)

    def _on_position(self, p, _ud) -> None:
        if math.isnan(self._time):
            return  # no vehicle clock yet
        vn, ve, vd = self._velocity
        sample = Sample(self._time, p.latitude_deg, p.longitude_deg, p.relative_altitude_m, p.absolute_altitude_m,
                        vn, ve, vd, self._yaw)
        with self._lock:
            self._samples.append(sample)

    def _on_flight_mode(self, mode, _ud) -> None:
        if mode != self.flight_mode:
            self.flight_mode = mode
            self.mode_history.append((self._time, mode))
            self.note(f"mode {mode.name}")

    def _on_armed(self, armed, _ud) -> None:
        if armed != self.armed:
            self.armed = armed
            self.note("armed" if armed else "disarmed")

    def _on_in_air(self, in_air, _ud) -> None:
        self.in_air = in_air

    def _on_landed_state(self, state, _ud) -> None:
        if state != self.landed_state:
            self.landed_state = state
            self.note(f"landed state {state.name}")

    def _on_health(self, health, _ud) -> None:
        self.health = health

    def _on_home(self, home, _ud) -> None:
        self.home = home

    def _on_status_text(self, status, _ud) -> None:
        self.last_status_text = status.text
        self.note(f"vehicle says ({status.type.name}): {status.text}")

    # -- reading ----------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """s, the vehicle clock."""
        return self._time

    @property
    def latest(self) -> Sample:
        with self._lock:
            return self._samples[-1]

    def samples_between(self, start: float, end: float = math.inf) -> list[Sample]:
        with self._lock:
            return [s for s in self._samples if start <= s.time <= end]

    def log(self, text: str) -> None:
        self.print_events()
        print(f"[{self._time:8.2f} s] {text}", flush=True)

    def print_events(self, prefix: str = "") -> None:
        """Print the queued mode changes, arming, landed-state changes and vehicle messages."""
        while True:
            try:
                t, text = self._events.get_nowait()
            except queue.Empty:
                return
            print(f"{prefix}[{t:8.2f} s] {text}", flush=True)

    def describe(self) -> str:
        s = self.latest
        text = (f"mode {self.flight_mode.name}, {'armed' if self.armed else 'disarmed'}, "
                f"{self.landed_state.name}, altitude {s.relative_alt:.2f} m, speed {s.horizontal_speed:.2f} m/s")
        h = self.health
        if h is not None:
            bad = [name for name in ("is_gyrometer_calibration_ok", "is_accelerometer_calibration_ok",
                                     "is_magnetometer_calibration_ok", "is_local_position_ok",
                                     "is_global_position_ok", "is_home_position_ok", "is_armable")
                   if not getattr(h, name)]
            if bad:
                text += f", health not OK: {', '.join(bad)}"
        if self.last_status_text:
            text += f", last message {self.last_status_text!r}"
        return text

    # -- waiting ----------------------------------------------------------------------------
    def check_alive(self, what: str) -> None:
        """FlightFailed if telemetry stopped STALL_S ago (wall clock) or MAVSDK lost the heartbeat."""
        silent = time.monotonic() - self._last_wall
        if silent > STALL_S or not self.system.is_connected():
            raise FlightFailed(f"lost the vehicle during {what}: no telemetry for {silent:.1f} s (wall clock)")

    def wait_until(self, condition: Callable[[], bool], timeout: float, what: str) -> None:
        """Return once `condition()` holds; FlightFailed after `timeout` s of vehicle time or a telemetry stall."""
        start = self._time
        wall_start = time.monotonic()
        wall_limit = timeout * WALL_PER_VEHICLE_S + WALL_SLACK_S
        while True:
            self.print_events()
            if condition():
                return
            self.check_alive(what)
            now = time.monotonic()
            if self._time - start > timeout:
                raise FlightFailed(f"{what}: not within {timeout:.0f} s (vehicle time); {self.describe()}")
            if now - wall_start > wall_limit:
                raise FlightFailed(f"{what}: not within {wall_limit:.0f} s of wall-clock time "
                                   f"(vehicle clock advanced only {self._time - start:.1f} s); {self.describe()}")
            time.sleep(POLL_S)

    def wait(self, seconds: float) -> None:
        """Let `seconds` of vehicle time pass."""
        end = self._time + seconds
        self.wait_until(lambda: self._time >= end, seconds + 1.0, f"{seconds:g} s to pass")

    def call(self, what: str, fn: Callable, *args):
        """A blocking MAVSDK call; its error becomes FlightFailed with the vehicle's last message."""
        try:
            return fn(*args)
        except MavsdkError as exc:
            result = getattr(exc, "result", None)
            reason = result.name if result is not None else str(exc)
            said = f" (vehicle said {self.last_status_text!r})" if self.last_status_text else ""
            raise FlightFailed(f"{what} failed: {reason}{said}") from None

    # -- flight phases -------------------------------------------------------------------------
    def wait_healthy(self, timeout: float = 30.0) -> None:
        """Gyro, accelerometer, magnetometer, local and global position and home OK, and armable."""
        def healthy() -> bool:
            h = self.health
            return (h is not None and h.is_gyrometer_calibration_ok and h.is_accelerometer_calibration_ok
                    and h.is_magnetometer_calibration_ok and h.is_local_position_ok and h.is_global_position_ok
                    and h.is_home_position_ok and h.is_armable and self.home is not None)
        self.wait_until(healthy, timeout, "health all OK and armable")
        self.log(f"healthy; home {self.home.latitude_deg:.7f}, {self.home.longitude_deg:.7f}, "
                 f"{self.home.absolute_altitude_m:.2f} m AMSL")

    def take_off(self, altitude: float) -> Sample:
        """Set MIS_TAKEOFF_ALT, arm, take off, wait for Hold at the altitude. Returns the sample before arming."""
        self.call("set_takeoff_altitude", self.action.set_takeoff_altitude, altitude)
        ground = self.latest
        self.call("arm", self.action.arm)
        self.call("takeoff", self.action.takeoff)
        tolerance = max(0.1, 0.05 * altitude)

        def up() -> bool:
            s = self.latest
            return (self.flight_mode == FlightMode.HOLD and self.in_air
                    and abs(s.relative_alt - altitude) < tolerance and abs(s.v_down) < 0.2)
        self.wait_until(up, 20.0 + 2.0 * altitude, f"take-off to {altitude:g} m and Hold")
        self.log(f"took off: {self.latest.relative_alt:.2f} m after {self._time - ground.time:.1f} s")
        return ground

    def land(self) -> Landing:
        """Land where it is; wait for touchdown and the auto-disarm."""
        start = self._time
        height = max(self.latest.relative_alt, 0.0)
        self.call("land", self.action.land)
        self.wait_until(lambda: self.landed_state == LandedState.ON_GROUND, 30.0 + 2.0 * height, "touchdown")
        touchdown = self._time
        self.wait_until(lambda: not self.armed, 15.0, "disarm after touchdown")
        final = self.latest
        last_half_metre = [s.v_down for s in self.samples_between(start, touchdown)
                           if s.relative_alt - final.relative_alt < 0.5]
        rate = max(last_half_metre) if last_half_metre else math.nan
        self.log(f"landed and disarmed; touchdown at {touchdown:.2f} s")
        return Landing(touchdown, rate, final)

    def land_if_flying(self) -> None:
        """After a failure: ask a flying vehicle to land, without waiting (best effort)."""
        if self.in_air and self.system.is_connected():
            self.log("asking the vehicle to land after the failure")
            try:
                self.action.land()
            except MavsdkError:
                pass


class Report:
    """What a script measured and whether each goal was met; printed at the end."""

    SOURCE = ("measured from telemetry, i.e. the vehicle's own estimate (GLOBAL_POSITION_INT, ATTITUDE), "
              "not ground truth")

    def __init__(self, title: str):
        self.title = title
        self.rows: list[tuple[str, str, str]] = []  # verdict ("ok", "FAIL" or "" for information), name, detail
        self.failures: list[str] = []

    def measure(self, name: str, value: float, unit: str = "", at_most: float | None = None,
                at_least: float | None = None, digits: int = 3) -> bool:
        ok = math.isfinite(value) and (at_most is None or value <= at_most) and (
            at_least is None or value >= at_least)
        limits = []
        if at_least is not None:
            limits.append(f">= {at_least:.{digits}f}")
        if at_most is not None:
            limits.append(f"<= {at_most:.{digits}f}")
        text = f"{value:.{digits}f} {unit}".rstrip()
        if not limits:
            self.info(name, text)
            return ok
        self._row(name, f"{text:<12} ({' and '.join(limits)})", ok)
        return ok

    def check(self, name: str, ok: bool, detail: str = "") -> bool:
        self._row(name, detail, ok)
        return ok

    def info(self, name: str, detail: str) -> None:
        self.rows.append(("", name, detail))

    def abort(self, reason: str) -> None:
        self._row("aborted", reason, False)

    def _row(self, name: str, detail: str, ok: bool) -> None:
        self.rows.append(("ok" if ok else "FAIL", name, detail))
        if not ok:
            self.failures.append(name)

    @property
    def passed(self) -> bool:
        return not self.failures

    def render(self) -> str:
        width = max([len(name) for _, name, _ in self.rows] + [10])
        lines = [f"== {self.title}: {'PASS' if self.passed else 'FAIL'}  ({self.SOURCE})"]
        lines += [f"   {verdict:<4}  {name:<{width}}  {detail}".rstrip() for verdict, name, detail in self.rows]
        return "\n".join(lines)


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number > 0")
    return value


def make_parser(name: str, description: str) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=f"python -m ground_scripts.{name}", description=description,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--connect", default=DEFAULT_CONNECT, metavar="URL",
                        help=f"MAVSDK connection URL (default {DEFAULT_CONNECT}, where `mavquad run` sends)")
    parser.add_argument("--connect-timeout", type=positive_float, default=10.0, metavar="S",
                        help="wall-clock seconds to wait for the autopilot (default 10)")
    parser.add_argument("--verbose", action="store_true", help="also print MAVSDK's own info messages")
    return parser


Fly = Callable[[Vehicle, argparse.Namespace, Report], None]


def run(parser: argparse.ArgumentParser, fly: Fly, argv: list[str] | None = None,
        validate: Callable[[argparse.Namespace], str | None] | None = None) -> int:
    """Parse, connect, fly, print the report; the exit status (EXIT_OK, EXIT_FAILED, EXIT_USAGE)."""
    args = parser.parse_args(argv)  # exits 2 on bad arguments
    problem = validate(args) if validate else None
    if problem:
        parser.error(problem)
    report = Report(parser.prog.split(".")[-1])
    wall_start = time.monotonic()
    vehicle = None
    vehicle_start = math.nan
    try:
        vehicle = Vehicle.connect(args.connect, args.connect_timeout, args.verbose)
        vehicle_start = vehicle.time
        fly(vehicle, args, report)
    except UsageError as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except FlightFailed as exc:
        report.abort(str(exc))
        if vehicle is not None:
            vehicle.land_if_flying()
    except KeyboardInterrupt:
        report.abort("interrupted")
        if vehicle is not None:
            vehicle.land_if_flying()
    finally:
        wall = time.monotonic() - wall_start
        if vehicle is not None:
            flown = vehicle.time - vehicle_start
            report.info("time", f"{flown:.1f} s vehicle, {wall:.1f} s wall ({flown / max(wall, 1e-9):.1f}x real time)")
            vehicle.close()
        else:
            report.info("time", f"{wall:.1f} s wall")
    print(report.render(), flush=True)
    return EXIT_OK if report.passed else EXIT_FAILED
