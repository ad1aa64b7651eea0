"""Seed 001's three flight goals, flown closed loop with sensor noise on (the firmware sees only sensors)."""

import numpy as np
from flying import logged, ready_vehicle, rms, take_off

from mavquad import goals
from mavquad.plant.wind import WindConfig
from mavquad.simulation import SimulationConfig


def test_goal_1_hover_at_1_m_for_2_minutes():
    _, r = goals.hover_1m()
    print(f"hover: altitude RMS error {r.altitude_rms_error * 100:.1f} cm, drift {r.horizontal_rms_drift:.3f} m")
    assert r.altitude_rms_error <= 0.05
    assert r.horizontal_rms_drift <= 0.3


def test_goal_2_circle_of_2_m_at_1_m_by_orbit():
    _, r = goals.circle_2m_orbit()
    print(f"orbit: {r}")
    assert r.radial_rms_error <= 0.10
    assert 0.9 <= r.altitude_min and r.altitude_max <= 1.1
    assert abs(r.mean_speed - 1.0) <= 0.1


def test_goal_2_circle_of_2_m_at_1_m_as_mission_loiter_turns():
    sim, r = goals.circle_2m_mission()
    print(f"loiter turns: {r}")
    assert r.radial_rms_error <= 0.10
    assert 0.9 <= r.altitude_min and r.altitude_max <= 1.1
    assert not sim.autopilot.status().armed  # landed and disarmed after the turns


def test_goal_3_takeoff_move_yaw_land():
    sim, r = goals.manoeuvre()
    print(f"manoeuvre: {r}")
    assert r.yaw_error <= 2.0
    assert 0.0 < r.touchdown_speed <= 0.5
    assert r.landing_miss <= 0.5
    assert r.disarmed and sim.plant.truth().on_ground


def test_wind_of_5_m_s_with_turbulence_hover_holds():
    sim = ready_vehicle(SimulationConfig(seed=15, wind=WindConfig(speed=5.0, direction=60.0, turbulence=1.0)))
    take_off(sim, 2.0, settle=5.0)
    start = sim.time
    sim.run_for(60.0)
    log = logged(sim, start)
    error = np.sqrt(log["x"] ** 2 + log["y"] ** 2 + (log["z"] + 2.0) ** 2)
    print(f"wind hover: position RMS error {rms(error):.3f} m")
    assert rms(error) <= 0.5
