"""Same seed and inputs, same flight bit for bit; the DroneCAN ESC bus flies what direct PWM flies."""

import numpy as np
from flying import global_point, ready_vehicle, take_off
from pymavlink.dialects.v20 import common as mav

from mavquad.plant.wind import WindConfig
from mavquad.simulation import SimulationConfig


def _flight(config: SimulationConfig):
    sim = ready_vehicle(config)
    take_off(sim, 2.0, settle=1.0)
    lat, lon, alt = global_point(sim, 4.0, -2.0, 3.0)
    assert sim.command(mav.MAV_CMD_DO_REPOSITION, -1, 1, 0, 0.8, lat, lon, alt).accepted
    sim.run_for(6.0)
    return sim


def test_same_seed_same_log_bit_for_bit():
    config = SimulationConfig(seed=41, wind=WindConfig(speed=3.0, direction=200.0, turbulence=0.8))
    a, b = _flight(config).log.array(), _flight(config).log.array()
    assert a.shape == b.shape and len(a) > 400
    assert np.array_equal(a, b, equal_nan=True)
    c = _flight(SimulationConfig(seed=42, wind=config.wind)).log.array()
    assert not np.array_equal(a[:, 1:4], c[:, 1:4])  # another seed really is another flight


def test_dronecan_bus_flies_the_same_trajectory_as_direct_pwm():
    pwm = _flight(SimulationConfig(seed=43, esc="pwm"))
    can = _flight(SimulationConfig(seed=43, esc="can"))
    a, b = pwm.log.array(), can.log.array()
    assert a.shape == b.shape
    position_error = np.linalg.norm(a[:, 1:4] - b[:, 1:4], axis=1)
    print(f"DroneCAN vs PWM: largest position difference {position_error.max() * 1000:.4f} mm")
    assert 0.0 < position_error.max() < 0.01  # quantised to 0.12 us steps: close, not identical
    telemetry = can.autopilot.esc_telemetry
    can.close()
    assert len(telemetry) == 4 and all(t.rpm > 5000 for t in telemetry)  # esc.Status came back over the bus
