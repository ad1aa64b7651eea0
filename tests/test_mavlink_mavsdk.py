"""Unmodified MAVSDK (the native `mavsdk` 4.x package) against the vehicle over loopback UDP.

The vehicle runs in a thread of this process at the stated speed-ups (each test also at 10x); MAVSDK
listens on its own port (udpin, as scripts do) and the vehicle sends to it.
"""

import math

import pytest

mavsdk = pytest.importorskip("mavsdk")

from mavsdk.plugins.action import Action, ActionError  # noqa: E402
from mavsdk.plugins.failure import Failure, FailureType, FailureUnit  # noqa: E402
from mavsdk.plugins.info import Info  # noqa: E402
from mavsdk.plugins.param import Param, ParamError  # noqa: E402
from mavsdk.plugins.telemetry import FlightMode, LandedState, Telemetry  # noqa: E402

from mavlink_support import assert_all_params_match, free_udp_port, mavsdk_autopilot, running_vehicle, wait_for  # noqa: E402

EARTH_RADIUS = 6_371_000.0


def _healthy(telemetry):
    h = telemetry.health()
    return h.is_global_position_ok and h.is_home_position_ok and h.is_armable and telemetry.health_all_ok()


def _distance(a_lat, a_lon, b_lat, b_lon):
    north = math.radians(b_lat - a_lat) * EARTH_RADIUS
    east = math.radians(b_lon - a_lon) * EARTH_RADIUS * math.cos(math.radians(a_lat))
    return math.hypot(north, east)


@pytest.mark.parametrize("speedup", [1.0, 10.0])
def test_connect_health_takeoff_goto_land(speedup):
    port = free_udp_port()
    with running_vehicle(port, speedup=speedup) as vehicle, mavsdk_autopilot(port) as system:
        telemetry, action, info = Telemetry(system), Action(system), Info(system)
        assert system.get_system_id() == 1 and system.has_autopilot()
        assert wait_for(lambda: _healthy(telemetry), 10), vars(telemetry.health())
        version = wait_for(lambda: _version(info), 5)
        assert (version.flight_sw_major, version.flight_sw_minor) == (1, 16)
        action.set_takeoff_altitude(4.0)
        assert action.get_takeoff_altitude() == pytest.approx(4.0)
        action.arm()
        assert wait_for(telemetry.armed, 2)
        action.takeoff()
        assert wait_for(lambda: telemetry.position().relative_altitude_m > 3.8, 15)
        assert wait_for(lambda: telemetry.flight_mode() == FlightMode.HOLD, 5)
        assert wait_for(lambda: telemetry.landed_state() == LandedState.IN_AIR, 1) and telemetry.in_air()
        home = telemetry.home()
        north = home.latitude_deg + math.degrees(10.0 / EARTH_RADIUS)
        action.goto_location(north, home.longitude_deg, home.absolute_altitude_m + 6.0, 0.0)
        assert wait_for(lambda: _distance(telemetry.position().latitude_deg, telemetry.position().longitude_deg,
                                          north, home.longitude_deg) < 1.0
                        and abs(telemetry.position().relative_altitude_m - 6.0) < 0.5, 15)
        action.land()
        assert wait_for(lambda: telemetry.flight_mode() == FlightMode.LAND, 2)
        assert wait_for(lambda: not telemetry.armed(), 20)
        assert not telemetry.in_air()
        assert vehicle.router.bad_frames == 0


def _version(info):
    try:
        return info.get_version()
    except Exception:  # InformationNotReceivedYet until AUTOPILOT_VERSION arrived
        return None


@pytest.mark.parametrize("speedup", [1.0, 10.0])
def test_parameters_get_set_and_get_all(speedup):
    port = free_udp_port()
    with running_vehicle(port, speedup=speedup) as vehicle, mavsdk_autopilot(port) as system:
        store = vehicle.sim.params
        param = Param(system)
        assert_all_params_match(store, param.get_all_params())
        param.set_param_int("SYS_FAILURE_EN", 1)
        assert param.get_param_int("SYS_FAILURE_EN") == 1 and store.get("SYS_FAILURE_EN") == 1
        param.set_param_float("MPC_XY_CRUISE", 7.5)
        assert param.get_param_float("MPC_XY_CRUISE") == 7.5
        param.set_param_int("COM_FLTMODE1", -1)
        assert param.get_param_int("COM_FLTMODE1") == -1
        with pytest.raises(ParamError):
            param.get_param_float("SYS_FAILURE_EN")  # an INT32 stays INT32
        with pytest.raises(ParamError):
            param.set_param_float("MPC_XY_CRUISE", 500.0)  # out of range
        assert store.get("MPC_XY_CRUISE") == 7.5
        with pytest.raises(ParamError):
            param.get_param_float("NO_SUCH_PARAM")


@pytest.mark.parametrize("speedup", [5.0, 10.0])
def test_gps_failure_injection_lands_the_vehicle(speedup):
    port = free_udp_port()
    with running_vehicle(port, speedup=speedup), mavsdk_autopilot(port) as system:
        telemetry, action, param = Telemetry(system), Action(system), Param(system)
        failure = Failure(system)  # created first: it must still hear SYS_FAILURE_EN change
        assert wait_for(lambda: _healthy(telemetry), 10)
        with pytest.raises(Exception):
            failure.inject(FailureUnit.SENSOR_GPS, FailureType.OFF, 0)  # disabled while SYS_FAILURE_EN = 0
        param.set_param_int("SYS_FAILURE_EN", 1)
        action.arm()
        action.takeoff()
        assert wait_for(lambda: telemetry.position().relative_altitude_m > 2.0, 10)
        assert wait_for(lambda: _inject(failure), 3)
        assert wait_for(lambda: not telemetry.health().is_global_position_ok, 3)
        assert wait_for(lambda: telemetry.flight_mode() == FlightMode.LAND, 3)
        assert wait_for(lambda: not telemetry.armed(), 20)
        with pytest.raises(ActionError):
            action.arm()  # no position, and LAND needs one: refused


def _inject(failure):
    try:
        failure.inject(FailureUnit.SENSOR_GPS, FailureType.OFF, 0)
        return True
    except Exception:  # DISABLED until the SYS_FAILURE_EN change has reached the plugin
        return False
