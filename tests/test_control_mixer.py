"""Mixer (control allocation) and ThrustCurve (motor output), against the frames' geometry and the plant's motors."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from firmware_model.control import Mixer, OutputGains, Rotor, ThrustCurve
from mavquad.analysis.trim import full_throttle_trim, hover_trim, trim_at_speed


def mixer_for(frame) -> Mixer:
    p = frame.propeller
    return Mixer([Rotor(x, y, spin) for (x, y, _), spin in frame.rotors()],
                 p.drag_torque_coefficient / p.thrust_coefficient)


@pytest.fixture(params=["frame", "plus_frame"])
def any_frame(request):
    return request.getfixturevalue(request.param)


def allocated(mixer: Mixer, motors, thrust: float):
    """Torque (N m per unit motor thrust) the motors make beyond the collective alone."""
    b = mixer.effectiveness
    return b[:3] @ (np.array(motors) - thrust)


def test_collective_alone_gives_every_motor_the_same_thrust(any_frame):
    out = mixer_for(any_frame).mix((0.0, 0.0, 0.0), 0.4)
    assert out.motors == pytest.approx((0.4,) * 4)
    assert out.saturated_positive == out.saturated_negative == (False, False, False)


def test_x_layout_signs_and_normalisation(frame):
    """PX4 order: 1 front-right ccw, 2 rear-left ccw, 3 front-left cw, 4 rear-right cw."""
    mixer = mixer_for(frame)
    h = 1.0 / math.sqrt(2.0)
    # Roll right (+x): the left motors (2, 3) speed up; unit roll moves each motor by 1/sqrt(2).
    assert mixer.mix((0.2, 0.0, 0.0), 0.5).motors == pytest.approx((0.5 - 0.2 * h, 0.5 + 0.2 * h, 0.5 + 0.2 * h, 0.5 - 0.2 * h))
    # Pitch up (+y): the front motors (1, 3) speed up.
    assert mixer.mix((0.0, 0.2, 0.0), 0.5).motors == pytest.approx((0.5 + 0.2 * h, 0.5 - 0.2 * h, 0.5 + 0.2 * h, 0.5 - 0.2 * h))
    # Yaw right (+z): the ccw motors (1, 2) speed up, their drag turns the body nose right; unit yaw moves each by 1.
    assert mixer.mix((0.0, 0.0, 0.2), 0.5).motors == pytest.approx((0.7, 0.7, 0.3, 0.3))


def test_plus_layout_signs_and_normalisation(plus_frame):
    """1 front, 2 right, 3 back, 4 left; 1 and 3 ccw."""
    mixer = mixer_for(plus_frame)
    assert mixer.mix((0.2, 0.0, 0.0), 0.5).motors == pytest.approx((0.5, 0.3, 0.5, 0.7))
    assert mixer.mix((0.0, 0.2, 0.0), 0.5).motors == pytest.approx((0.7, 0.5, 0.3, 0.5))
    assert mixer.mix((0.0, 0.0, 0.2), 0.5).motors == pytest.approx((0.7, 0.3, 0.7, 0.3))


def test_unsaturated_torque_is_allocated_exactly_on_each_axis(any_frame):
    """Through the effectiveness matrix, each axis gets torque in proportion to its own setpoint only."""
    mixer = mixer_for(any_frame)
    unit = [allocated(mixer, mixer.mix(tuple(0.1 if i == k else 0.0 for i in range(3)), 0.5).motors, 0.5)[k] / 0.1
            for k in range(3)]
    torque_sp = (0.12, -0.07, 0.05)
    out = mixer.mix(torque_sp, 0.45)
    assert allocated(mixer, out.motors, 0.45) == pytest.approx([u * t for u, t in zip(unit, torque_sp)], abs=1e-12)
    assert out.saturated_positive == out.saturated_negative == (False, False, False)


def test_collective_is_lowered_or_raised_to_keep_roll_and_pitch(frame):
    mixer = mixer_for(frame)
    high = mixer.mix((0.5, 0.0, 0.0), 0.95)
    assert max(high.motors) == pytest.approx(1.0)
    assert high.motors[1] - high.motors[0] == pytest.approx(2 * 0.5 / math.sqrt(2.0))
    low = mixer.mix((0.0, -0.5, 0.0), 0.0)
    assert min(low.motors) == pytest.approx(0.0)
    assert low.motors[1] - low.motors[0] == pytest.approx(2 * 0.5 / math.sqrt(2.0))
    assert high.saturated_positive == low.saturated_negative == (False, False, False)


def test_roll_and_pitch_beyond_the_motor_range_are_scaled_together(frame):
    mixer = mixer_for(frame)
    out = mixer.mix((1.0, -0.5, 0.0), 0.5)
    assert min(out.motors) == pytest.approx(0.0) and max(out.motors) == pytest.approx(1.0)
    # The tilt direction is kept: the X frame's roll and pitch units are the same torque.
    torque = allocated(mixer, out.motors, sum(out.motors) / 4)
    assert torque[1] / torque[0] == pytest.approx(-0.5)
    assert torque[0] < allocated(mixer, mixer.mix((0.5, 0.0, 0.0), 0.5).motors, 0.5)[0] * 2.0
    assert out.saturated_positive == (True, False, False)
    assert out.saturated_negative == (False, True, False)


def test_yaw_is_cut_first_and_flagged(frame):
    mixer = mixer_for(frame)
    out = mixer.mix((0.2, 0.1, -0.8), 0.3)
    assert all(0.0 <= m <= 1.0 for m in out.motors)
    # Roll, pitch and collective as asked; yaw gets what is left.
    reference = mixer.mix((0.2, 0.1, 0.0), 0.3)
    torque = allocated(mixer, out.motors, 0.3)
    assert torque[:2] == pytest.approx(allocated(mixer, reference.motors, 0.3)[:2], abs=1e-12)
    assert sum(out.motors) / 4 == pytest.approx(0.3)
    assert torque[2] < 0.0
    assert min(out.motors) == pytest.approx(0.0)
    assert out.saturated_negative == (False, False, True)
    assert out.saturated_positive == (False, False, False)


def test_outputs_stay_in_range_and_flags_tell_the_truth(any_frame):
    """Random demands: motors always in [0, 1]; an axis not flagged got exactly the torque asked."""
    mixer = mixer_for(any_frame)
    unit = [allocated(mixer, mixer.mix(tuple(0.01 if i == k else 0.0 for i in range(3)), 0.5).motors, 0.5)[k] / 0.01
            for k in range(3)]
    rng = random.Random(7)
    for _ in range(2000):
        torque_sp = tuple(rng.uniform(-1.2, 1.2) for _ in range(3))
        out = mixer.mix(torque_sp, rng.uniform(-0.1, 1.1))
        assert all(0.0 <= m <= 1.0 for m in out.motors)
        got = allocated(mixer, out.motors, sum(out.motors) / len(out.motors))
        for k in range(3):
            if not (out.saturated_positive[k] or out.saturated_negative[k]):
                assert got[k] == pytest.approx(unit[k] * torque_sp[k], abs=1e-9)
            else:
                assert out.saturated_positive[k] == (got[k] < unit[k] * torque_sp[k])


def test_rejects_too_few_rotors_and_bad_moment_ratio():
    with pytest.raises(ValueError):
        Mixer([Rotor(1.0, 0.0, 1), Rotor(-1.0, 0.0, 1), Rotor(0.0, 1.0, -1)], 0.02)
    with pytest.raises(ValueError):
        Mixer([Rotor(1.0, 0.0, 1), Rotor(-1.0, 0.0, 1), Rotor(0.0, 1.0, -1), Rotor(0.0, -1.0, -1)], 0.0)


# --- ThrustCurve -------------------------------------------------------------------------------


def test_thrust_curve_end_points_and_disarmed():
    curve = ThrustCurve()
    g = OutputGains()
    assert curve.pwm(0.0) == g.pwm_min
    assert curve.pwm(1.0) == pytest.approx(g.pwm_max)
    assert curve.pwm(-0.5) == g.pwm_min and curve.pwm(1.5) == pytest.approx(g.pwm_max)
    assert curve.update((0.3, 0.4, 0.5, 0.6), armed=False) == (g.pwm_disarmed,) * 4


@pytest.mark.parametrize("factor", [0.0, 0.3, 0.78, 1.0])
def test_thrust_curve_round_trip(factor):
    curve = ThrustCurve(OutputGains(thrust_model_factor=factor))
    for t in np.linspace(0.0, 1.0, 21):
        assert curve.thrust(curve.pwm(float(t))) == pytest.approx(float(t), abs=1e-12)
    # The model: t = (1 - f) u + f u^2 at a throttle u.
    assert curve.thrust(1250.0) == pytest.approx((1.0 - factor) * 0.25 + factor * 0.0625)


def fitted_thrust_model_factor(frame, soc: float) -> tuple[float, float]:
    """THR_MDL_FAC that best fits the plant's steady thrust / full thrust against ESC duty, and the worst residual."""
    w_max = full_throttle_trim(frame, soc).rotor_speed
    points = [trim_at_speed(frame, w, soc) for w in np.linspace(0.05, 1.0, 60) * w_max]
    u = np.array([p.duty for p in points])
    t = np.array([p.thrust for p in points]) / points[-1].thrust
    # t - u = f (u^2 - u): linear least squares in f.
    basis = u * u - u
    f = float(basis @ (t - u) / (basis @ basis))
    return f, float(np.max(np.abs((1.0 - f) * u + f * u * u - t)))


def test_default_thrust_model_factor_fits_the_plant(frame):
    """Fails if the plant's motor chain changes enough that THR_MDL_FAC should be refitted."""
    default = OutputGains().thrust_model_factor
    for soc in (1.0, 0.5):
        f, worst = fitted_thrust_model_factor(frame, soc)
        assert f == pytest.approx(default, abs=0.02), f"soc {soc}: fitted THR_MDL_FAC {f:.3f}"
        assert worst < 0.03  # thrust fraction: the quadratic model is good to a few percent
    # And the curve puts the plant's hover at its weight share of full thrust.
    trim = hover_trim(frame)
    expected = trim.thrust / full_throttle_trim(frame).thrust
    assert ThrustCurve().thrust(trim.pwm) == pytest.approx(expected, abs=0.01)
