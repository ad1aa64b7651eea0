"""MAVSDK's gRPC API (`mavsdk-grpc`, with its bundled mavsdk_server) against the vehicle, the way the
MAVSDK-Python examples are written (`mission.py`, `takeoff_and_land.py`, `geofence.py`).

The vehicle runs in a thread of this process at 10x (the examples' flight also at 5x); mavsdk_server is its
own process, listening on its own loopback UDP port, serving gRPC on a free TCP port.
"""

import asyncio
import contextlib
import math
import socket

import pytest

mavsdk = pytest.importorskip("mavsdk_grpc")

from mavsdk_grpc import System  # noqa: E402
from mavsdk_grpc.action import OrbitYawBehavior  # noqa: E402
from mavsdk_grpc.failure import FailureError, FailureType, FailureUnit  # noqa: E402
from mavsdk_grpc.geofence import FenceType, GeofenceData, Point, Polygon  # noqa: E402
from mavsdk_grpc.mission import MissionItem, MissionPlan  # noqa: E402
from mavsdk_grpc.offboard import PositionNedYaw, VelocityBodyYawspeed, VelocityNedYaw  # noqa: E402
from mavsdk_grpc.param import ParamError  # noqa: E402
from mavsdk_grpc.telemetry import FlightMode  # noqa: E402


from mavlink_support import assert_all_params_match, free_udp_port, running_vehicle  # noqa: E402

EARTH_RADIUS = 6_371_000.0


def _free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def _first(stream, predicate=lambda v: True, timeout: float = 10.0):
    async def scan():
        async for value in stream:
            if predicate(value):
                return value

    return await asyncio.wait_for(scan(), timeout)


def _item(lat, lon, alt, speed, fly_through):
    return MissionItem(lat, lon, alt, speed, fly_through, math.nan, math.nan, MissionItem.CameraAction.NONE,
                       math.nan, math.nan, math.nan, math.nan, math.nan, MissionItem.VehicleAction.NONE)


async def _fly(port: int):
    drone = System(port=_free_tcp_port())
    await drone.connect(system_address=f"udpin://127.0.0.1:{port}")
    try:
        await _first(drone.core.connection_state(), lambda s: s.is_connected)
        await _first(drone.telemetry.health(), lambda h: h.is_global_position_ok and h.is_home_position_ok)
        home = await _first(drone.telemetry.home())
        # geofence.py: a square around home.
        d = 0.0005
        polygon = Polygon([Point(home.latitude_deg + a, home.longitude_deg + b)
                           for a, b in ((-d, -d), (-d, d), (d, d), (d, -d))], FenceType.INCLUSION)
        await drone.geofence.upload_geofence(GeofenceData([polygon], []))
        # mission.py: three fly-through waypoints, RTL after the mission, no take-off item.
        dlat = math.degrees(15.0 / EARTH_RADIUS)
        items = [_item(home.latitude_deg + dlat, home.longitude_deg, 12, 6, True),
                 _item(home.latitude_deg + dlat, home.longitude_deg + dlat, 12, 6, True),
                 _item(home.latitude_deg, home.longitude_deg + dlat, 12, 6, True)]
        await drone.mission.set_return_to_launch_after_mission(True)
        await drone.mission.upload_mission(MissionPlan(items))
        downloaded = await drone.mission.download_mission()
        assert len(downloaded.mission_items) == 3
        for got, sent in zip(downloaded.mission_items, items):
            assert (got.latitude_deg, got.longitude_deg, got.relative_altitude_m, got.speed_m_s,
                    got.is_fly_through) == pytest.approx((sent.latitude_deg, sent.longitude_deg,
                                                          sent.relative_altitude_m, sent.speed_m_s,
                                                          sent.is_fly_through))
        await drone.action.arm()
        await drone.mission.start_mission()
        await _first(drone.telemetry.flight_mode(), lambda m: m == FlightMode.MISSION, 5)
        await _first(drone.telemetry.in_air(), lambda a: a, 10)
        await _first(drone.mission.mission_progress(), lambda p: p.current == p.total == 3, 30)
        assert await drone.mission.is_mission_finished()
        await _first(drone.telemetry.armed(), lambda a: not a, 40)
        position = await _first(drone.telemetry.position())
        north = math.radians(position.latitude_deg - home.latitude_deg) * EARTH_RADIUS
        east = math.radians(position.longitude_deg - home.longitude_deg) * EARTH_RADIUS * math.cos(
            math.radians(home.latitude_deg))
        assert math.hypot(north, east) < 2.0  # back home
        # takeoff_and_land.py
        await drone.action.set_takeoff_altitude(3.0)
        await drone.action.arm()
        await drone.action.takeoff()
        await _first(drone.telemetry.position(), lambda p: p.relative_altitude_m > 2.8, 10)
        await drone.action.land()
        await _first(drone.telemetry.armed(), lambda a: not a, 20)
    finally:
        drone._stop_mavsdk_server()


@pytest.mark.parametrize("speedup", [5.0, 10.0])
def test_grpc_geofence_mission_rtl_and_takeoff_land(speedup):
    port = free_udp_port()
    with running_vehicle(port, speedup=speedup) as vehicle:
        asyncio.run(_fly(port))
        assert vehicle.sim.autopilot.missions.fence.items  # the fence arrived


SPEEDUP = 10.0


def _distance(a_lat, a_lon, b_lat, b_lon):
    north = math.radians(b_lat - a_lat) * EARTH_RADIUS
    east = math.radians(b_lon - a_lon) * EARTH_RADIUS * math.cos(math.radians(a_lat))
    return math.hypot(north, east)


@contextlib.asynccontextmanager
async def _healthy_drone(port: int):
    """A System connected through its own mavsdk_server, once the vehicle reports all health OK."""
    drone = System(port=_free_tcp_port())
    await drone.connect(system_address=f"udpin://127.0.0.1:{port}")
    try:
        await _first(drone.core.connection_state(), lambda s: s.is_connected)
        await _first(drone.telemetry.health_all_ok(), lambda ok: ok)
        await _first(drone.telemetry.health(), lambda h: h.is_armable)
        yield drone
    finally:
        drone._stop_mavsdk_server()


def _run(scenario, timeout: float = 60.0):
    """scenario(drone, vehicle) against a vehicle at SPEEDUP, bounded in wall time."""
    port = free_udp_port()
    with running_vehicle(port, speedup=SPEEDUP) as vehicle:
        async def main():
            async with _healthy_drone(port) as drone:
                await scenario(drone, vehicle)

        asyncio.run(asyncio.wait_for(main(), timeout))


async def _land_and_disarm(drone):
    await drone.action.land()
    await _first(drone.telemetry.armed(), lambda a: not a, 25)


def test_grpc_takeoff_to_mis_takeoff_alt_goto_and_orbit():
    async def scenario(drone, vehicle):
        takeoff_alt = await drone.param.get_param_float("MIS_TAKEOFF_ALT")
        assert takeoff_alt == vehicle.sim.params.get("MIS_TAKEOFF_ALT")
        home = await _first(drone.telemetry.home())
        await drone.action.arm()
        await drone.action.takeoff()
        await _first(drone.telemetry.position(), lambda p: abs(p.relative_altitude_m - takeoff_alt) < 0.3, 10)
        await _first(drone.telemetry.flight_mode(), lambda m: m == FlightMode.HOLD, 5)
        await _first(drone.telemetry.in_air(), lambda a: a, 1)
        north = home.latitude_deg + math.degrees(10.0 / EARTH_RADIUS)
        await drone.action.goto_location(north, home.longitude_deg, home.absolute_altitude_m + 6.0, 0.0)
        await _first(drone.telemetry.position(),
                     lambda p: _distance(p.latitude_deg, p.longitude_deg, north, home.longitude_deg) < 1.0
                     and abs(p.relative_altitude_m - 6.0) < 0.5, 10)
        # An orbit of 8 m around a centre 8 m north of home, at an AMSL altitude 7 m above home.
        lat = home.latitude_deg + math.degrees(8.0 / EARTH_RADIUS)
        lon = home.longitude_deg
        await drone.action.do_orbit(8.0, 3.0, OrbitYawBehavior.HOLD_FRONT_TO_CIRCLE_CENTER, lat, lon,
                                    home.absolute_altitude_m + 7.0)
        await _first(drone.telemetry.flight_mode(), lambda m: m == FlightMode.POSCTL, 2)  # PX4's POSCTL/ORBIT

        def on_circle(p):
            return (abs(_distance(lat, lon, p.latitude_deg, p.longitude_deg) - 8.0) < 1.0
                    and abs(p.relative_altitude_m - 7.0) < 0.7)

        first = await _first(drone.telemetry.position(), on_circle, 10)
        await _first(drone.telemetry.position(), lambda p: on_circle(p) and _distance(
            first.latitude_deg, first.longitude_deg, p.latitude_deg, p.longitude_deg) > 5.0, 6)
        await _land_and_disarm(drone)

    _run(scenario)


def test_grpc_offboard_position_and_velocity_from_the_ground():
    async def scenario(drone, vehicle):
        start = (await _first(drone.telemetry.position_velocity_ned())).position
        await drone.action.arm()
        await drone.offboard.set_position_ned(PositionNedYaw(start.north_m, start.east_m, start.down_m, 0.0))
        await drone.offboard.start()
        await _first(drone.telemetry.flight_mode(), lambda m: m == FlightMode.OFFBOARD, 2)

        async def reach(n, e, d, tol=0.4):
            await _first(drone.telemetry.position_velocity_ned(), lambda pv: abs(pv.position.north_m - n) < tol
                         and abs(pv.position.east_m - e) < tol and abs(pv.position.down_m - d) < tol, 6)

        await drone.offboard.set_position_ned(PositionNedYaw(start.north_m, start.east_m, start.down_m - 5.0, 0.0))
        await reach(start.north_m, start.east_m, start.down_m - 5.0)
        await drone.offboard.set_position_ned(
            PositionNedYaw(start.north_m + 5.0, start.east_m, start.down_m - 5.0, 90.0))
        await reach(start.north_m + 5.0, start.east_m, start.down_m - 5.0)
        await _first(drone.telemetry.heading(), lambda h: abs(h.heading_deg - 90.0) < 5.0, 3)
        await drone.offboard.set_velocity_ned(VelocityNedYaw(0.0, 2.0, 0.0, 90.0))
        await _first(drone.telemetry.velocity_ned(), lambda v: abs(v.east_m_s - 2.0) < 0.3, 4)
        # Body frame: forward is east now (heading 90 deg).
        await drone.offboard.set_velocity_body(VelocityBodyYawspeed(-1.5, 0.0, 0.0, 0.0))
        await _first(drone.telemetry.velocity_ned(), lambda v: abs(v.east_m_s + 1.5) < 0.3, 4)
        assert await _first(drone.telemetry.flight_mode()) == FlightMode.OFFBOARD  # the setpoint stream held
        assert await drone.offboard.is_active()
        await drone.offboard.stop()
        await _first(drone.telemetry.flight_mode(), lambda m: m == FlightMode.HOLD, 2)
        await _land_and_disarm(drone)

    _run(scenario)


def test_grpc_manual_control_in_position_mode():
    async def scenario(drone, vehicle):
        stick = [0.0, 0.0, 0.5, 0.0]  # x forward, y right, z throttle (0.5 centre), r yaw

        async def pilot():  # one MANUAL_CONTROL per call: a script repeats it, here at 20 Hz
            while True:
                await drone.manual_control.set_manual_control_input(*stick)
                await asyncio.sleep(0.05)

        sticks = asyncio.create_task(pilot())
        try:
            await drone.action.arm()
            await drone.action.takeoff()
            await _first(drone.telemetry.position(), lambda p: p.relative_altitude_m > 2.3, 10)
            await drone.manual_control.start_position_control()
            await _first(drone.telemetry.flight_mode(), lambda m: m == FlightMode.POSCTL, 2)
            stick[0] = 0.8
            await _first(drone.telemetry.velocity_ned(), lambda v: v.north_m_s > 2.0, 4)
            stick[0], stick[2] = 0.0, 0.9
            await _first(drone.telemetry.velocity_ned(), lambda v: v.down_m_s < -1.0, 4)
            stick[2] = 0.5
            await _first(drone.telemetry.velocity_ned(),
                         lambda v: abs(v.north_m_s) < 0.3 and abs(v.down_m_s) < 0.3, 6)
            assert await _first(drone.telemetry.flight_mode()) == FlightMode.POSCTL
        finally:
            sticks.cancel()
        await _land_and_disarm(drone)

    _run(scenario)


def test_grpc_parameters_get_set_and_get_all():
    async def scenario(drone, vehicle):
        store = vehicle.sim.params
        assert_all_params_match(store, await drone.param.get_all_params())
        await drone.param.set_param_int("SYS_FAILURE_EN", 1)
        assert await drone.param.get_param_int("SYS_FAILURE_EN") == 1 and store.get("SYS_FAILURE_EN") == 1
        await drone.param.set_param_float("MPC_XY_CRUISE", 7.5)
        assert await drone.param.get_param_float("MPC_XY_CRUISE") == 7.5
        with pytest.raises(ParamError):
            await drone.param.get_param_float("SYS_FAILURE_EN")  # an INT32 stays INT32
        with pytest.raises(ParamError):
            await drone.param.set_param_float("MPC_XY_CRUISE", 500.0)  # out of range
        assert store.get("MPC_XY_CRUISE") == 7.5
        with pytest.raises(ParamError):
            await drone.param.get_param_float("NO_SUCH_PARAM")

    _run(scenario)


def test_grpc_gps_failure_injection_lands_and_disarms():
    async def scenario(drone, vehicle):
        assert vehicle.sim.params.get("SYS_FAILURE_EN") == 0
        with pytest.raises(FailureError):
            await drone.failure.inject(FailureUnit.SENSOR_GPS, FailureType.OFF, 0)  # disabled by default
        await drone.param.set_param_int("SYS_FAILURE_EN", 1)
        await drone.action.arm()
        await drone.action.takeoff()
        await _first(drone.telemetry.position(), lambda p: p.relative_altitude_m > 2.0, 10)
        for _ in range(30):  # DISABLED until the SYS_FAILURE_EN change has reached the plugin
            try:
                await drone.failure.inject(FailureUnit.SENSOR_GPS, FailureType.OFF, 0)
                break
            except FailureError:
                await asyncio.sleep(0.1)
        else:
            pytest.fail("GPS failure injection never accepted")
        await _first(drone.telemetry.health(), lambda h: not h.is_global_position_ok, 3)
        await _first(drone.telemetry.flight_mode(), lambda m: m == FlightMode.LAND, 3)  # the GPS-loss failsafe
        await _first(drone.telemetry.armed(), lambda a: not a, 20)

    _run(scenario)
