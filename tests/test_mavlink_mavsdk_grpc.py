"""MAVSDK's gRPC API (`mavsdk-grpc`, with its bundled mavsdk_server) against the vehicle, the way the
MAVSDK-Python examples are written (`mission.py`, `takeoff_and_land.py`, `geofence.py`).

The vehicle runs in a thread of this process at 5x; mavsdk_server is its own process, listening on its
own loopback UDP port, serving gRPC on a free TCP port.
"""

import asyncio
import math
import socket

import pytest

mavsdk = pytest.importorskip("mavsdk_grpc")

from mavsdk_grpc import System  # noqa: E402
from mavsdk_grpc.geofence import FenceType, GeofenceData, Point, Polygon  # noqa: E402
from mavsdk_grpc.mission import MissionItem, MissionPlan  # noqa: E402
from mavsdk_grpc.telemetry import FlightMode  # noqa: E402

from mavlink_support import free_udp_port, running_vehicle  # noqa: E402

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


def test_grpc_geofence_mission_rtl_and_takeoff_land():
    port = free_udp_port()
    with running_vehicle(port, speedup=5.0) as vehicle:
        asyncio.run(_fly(port))
        assert vehicle.sim.autopilot.missions.fence.items  # the fence arrived
