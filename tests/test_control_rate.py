"""RateController: PID terms, derivative filter, anti-windup, limits."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from firmware_model.control import RateController, RateGains

DT = 0.002
NONE = (False, False, False)
ONLY_P = RateGains(roll_i=0.0, roll_d=0.0, pitch_i=0.0, pitch_d=0.0, yaw_i=0.0, yaw_d=0.0)


def test_proportional_and_feed_forward_per_axis():
    gains = replace(ONLY_P, roll_p=0.1, pitch_p=0.2, yaw_p=0.3, roll_ff=0.05, pitch_ff=0.0, yaw_ff=0.01)
    rc = RateController(gains)
    torque = rc.update((0.5, -1.0, 0.2), (1.0, 0.0, -0.2), DT)
    assert torque == pytest.approx((0.1 * 0.5 + 0.05 * 1.0, 0.2 * 1.0, 0.3 * -0.4 + 0.01 * -0.2))


def test_output_is_clamped_to_the_torque_limit():
    rc = RateController(replace(ONLY_P, torque_limit=0.8))
    assert rc.update((0.0, 0.0, 0.0), (100.0, -100.0, 0.1), DT) == pytest.approx((0.8, -0.8, ONLY_P.yaw_p * 0.1))


def test_integral_accumulates_and_is_clamped():
    gains = RateGains()
    rc = RateController(gains)
    rc.update((0.0, 0.0, 0.0), (0.5, 0.0, 0.0), DT)
    assert rc.integral[0] == pytest.approx(gains.roll_i * 0.5 * DT)
    for _ in range(20000):
        rc.update((0.0, 0.0, 0.0), (0.5, -0.5, 0.5), DT)
    assert rc.integral == pytest.approx((gains.roll_integrator_limit, -gains.pitch_integrator_limit,
                                         gains.yaw_integrator_limit))


def test_integral_freezes_only_in_the_saturated_direction():
    rc = RateController()
    rc.update((0.0, 0.0, 0.0), (1.0, 1.0, -1.0), DT)
    before = rc.integral
    # Roll saturated positive and the error pushes positive: hold. Pitch not saturated: integrate.
    # Yaw saturated positive but the error is negative (unwinding): integrate.
    rc.update((0.0, 0.0, 0.0), (1.0, 1.0, -1.0), DT, (True, False, True), NONE)
    assert rc.integral[0] == before[0]
    assert rc.integral[1] > before[1]
    assert rc.integral[2] < before[2]
    before = rc.integral
    rc.update((0.0, 0.0, 0.0), (1.0, 1.0, -1.0), DT, NONE, (False, False, True))
    assert rc.integral[0] > before[0]
    assert rc.integral[2] == before[2]


def test_derivative_acts_on_the_measurement_not_the_setpoint():
    rc = RateController()
    rc.update((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), DT)
    # A setpoint step: only P acts at once (the integral has had nothing to integrate yet).
    assert rc.update((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), DT) == pytest.approx((RateGains().roll_p, 0.0, 0.0))
    # The same error from a measured rate step: the derivative opposes the measured change.
    rc.reset()
    rc.update((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), DT)
    assert rc.update((-1.0, 0.0, 0.0), (0.0, 0.0, 0.0), DT)[0] > RateGains().roll_p


def test_derivative_low_pass_has_the_configured_cutoff():
    gains = replace(ONLY_P, roll_p=0.0, roll_d=0.01, derivative_cutoff=20.0)
    rc = RateController(gains)
    accel = 50.0  # rad/s^2, a steady ramp of the measured roll rate
    tau = 1.0 / (2.0 * math.pi * gains.derivative_cutoff)
    n_tau = round(tau / DT)
    outputs = [rc.update((accel * k * DT, 0.0, 0.0), (0.0, 0.0, 0.0), DT)[0] for k in range(400)]
    # After about one time constant the filtered derivative is ~63 % of the true one; long after, all of it.
    assert -outputs[n_tau] / (gains.roll_d * accel) == pytest.approx(1.0 - math.exp(-1.0), abs=0.05)
    assert outputs[-1] == pytest.approx(-gains.roll_d * accel, rel=1e-6)
    assert rc.angular_acceleration[0] == pytest.approx(accel, rel=1e-6)


def test_reset_forgets_integral_and_derivative_history():
    rc = RateController()
    for k in range(100):
        rc.update((0.01 * k, 0.0, 0.0), (1.0, 1.0, 1.0), DT)
    rc.reset()
    assert rc.integral == (0.0, 0.0, 0.0)
    assert rc.angular_acceleration == (0.0, 0.0, 0.0)
    # The first update after a reset has no derivative kick from the old history.
    fresh = RateController()
    assert rc.update((5.0, 0.0, 0.0), (0.0, 0.0, 0.0), DT) == fresh.update((5.0, 0.0, 0.0), (0.0, 0.0, 0.0), DT)


def test_stabilises_a_rigid_body_with_motor_lag():
    """A roll axis with a 45 ms first-order torque lag: the default gains settle on the setpoint."""
    accel_per_unit, lag = 530.0, 0.045  # rad/s^2 per unit torque, s: the default plant near hover
    rc = RateController()
    rate, torque, peak = 0.0, 0.0, 0.0
    for _ in range(1500):
        cmd = rc.update((rate, 0.0, 0.0), (2.0, 0.0, 0.0), DT)[0]
        torque += (cmd - torque) * DT / lag
        rate += accel_per_unit * torque * DT
        peak = max(peak, rate)
    assert peak < 2.0 * 1.25
    assert rate == pytest.approx(2.0, abs=0.01)
