"""Default controller gains, tuned for the default plant (frame quad_x).

One frozen dataclass per controller. Each field names the PX4 parameter it
stands for; units are SI (angles in rad, rates in rad/s) where PX4 uses
degrees, and the torque and thrust outputs are PX4's normalised units.

The plant these were tuned on: 0.82 kg, J = diag(0.0081, 0.0081, 0.0162)
kg m^2, 0.29 m arms in X, geared motors with a ~45 ms speed time constant
near hover, thrust-to-weight ~3.7 on a full battery and ~3.1 at half charge.
Through the mixer's normalisation a unit roll torque setpoint gives that
plant ~530 rad/s^2 on a full battery, a unit yaw torque ~34 rad/s^2.
The gains hold at the loop rates of `LoopRates`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class LoopRates:
    """Controller rates (Hz) the defaults were tuned at."""

    rate: float = 500.0  # RateController
    attitude: float = 250.0  # AttitudeController
    position: float = 50.0  # PositionController


@dataclass(frozen=True, slots=True)
class RateGains:
    """Body-rate PID, normalised torque per rad/s (PX4 MC_*RATE_*)."""

    # Roll/pitch: PX4's stock values suit this plant: a 1 rad/s step reaches
    # 90 % in ~50 ms with ~4 % overshoot; up to ~2x P stays well damped.
    # Yaw is authority-limited (rotor drag), not gain-limited.
    roll_p: float = 0.15  # MC_ROLLRATE_P
    roll_i: float = 0.20  # MC_ROLLRATE_I
    roll_d: float = 0.003  # MC_ROLLRATE_D
    roll_ff: float = 0.0  # MC_ROLLRATE_FF
    pitch_p: float = 0.15  # MC_PITCHRATE_P
    pitch_i: float = 0.20  # MC_PITCHRATE_I
    pitch_d: float = 0.003  # MC_PITCHRATE_D
    pitch_ff: float = 0.0  # MC_PITCHRATE_FF
    yaw_p: float = 0.30  # MC_YAWRATE_P
    yaw_i: float = 0.10  # MC_YAWRATE_I
    yaw_d: float = 0.0  # MC_YAWRATE_D
    yaw_ff: float = 0.0  # MC_YAWRATE_FF
    roll_integrator_limit: float = 0.30  # MC_RR_INT_LIM
    pitch_integrator_limit: float = 0.30  # MC_PR_INT_LIM
    yaw_integrator_limit: float = 0.30  # MC_YR_INT_LIM
    derivative_cutoff: float = 30.0  # Hz, IMU_DGYRO_CUTOFF: low-pass on the measured angular acceleration
    torque_limit: float = 1.0  # per axis, the normalised torque range of the mixer


@dataclass(frozen=True, slots=True)
class AttitudeGains:
    """Quaternion attitude P controller (PX4 MC_*_P, MC_*RATE_MAX)."""

    roll_p: float = 9.0  # MC_ROLL_P, rad/s per rad
    pitch_p: float = 9.0  # MC_PITCH_P
    yaw_p: float = 3.0  # MC_YAW_P
    yaw_weight: float = 0.4  # MC_YAW_WEIGHT: yaw's share of the error while tilt is corrected
    roll_rate_max: float = math.radians(220.0)  # MC_ROLLRATE_MAX
    pitch_rate_max: float = math.radians(220.0)  # MC_PITCHRATE_MAX
    yaw_rate_max: float = math.radians(200.0)  # MC_YAWRATE_MAX


@dataclass(frozen=True, slots=True)
class PositionGains:
    """Position P, velocity PID, thrust and tilt limits (PX4 MPC_*)."""

    # Higher than PX4's stock values: with no acceleration feed-forward, a
    # 2 m circle at 1 m/s needs a stiff loop to stay within a few cm. xy_p
    # stays at 1.5 so that a raw 5 m position step can still brake within
    # the tilt limit without overshoot. D is at its minimum: it acts on the measured
    # acceleration and so resists the centripetal acceleration of a turn.
    xy_p: float = 1.5  # MPC_XY_P, 1/s
    z_p: float = 1.5  # MPC_Z_P, 1/s
    xy_vel_p: float = 5.0  # MPC_XY_VEL_P_ACC, m/s^2 per m/s (PX4's maximum)
    xy_vel_i: float = 4.0  # MPC_XY_VEL_I_ACC, m/s^3 per m/s
    xy_vel_d: float = 0.1  # MPC_XY_VEL_D_ACC, m/s^2 per m/s^2 (PX4's minimum)
    z_vel_p: float = 6.0  # MPC_Z_VEL_P_ACC
    z_vel_i: float = 3.0  # MPC_Z_VEL_I_ACC
    z_vel_d: float = 0.0  # MPC_Z_VEL_D_ACC
    vel_derivative_cutoff: float = 5.0  # Hz, low-pass on the velocity derivative (PX4 takes the EKF's)
    # The plant needs 0.27 on a full battery, 0.32 at half; the z integral takes the rest.
    hover_thrust: float = 0.30  # MPC_THR_HOVER, normalised collective that holds 1 g
    thrust_min: float = 0.12  # MPC_THR_MIN
    thrust_max: float = 1.0  # MPC_THR_MAX
    thrust_xy_margin: float = 0.3  # MPC_THR_XY_MARG: horizontal thrust kept when vertical saturates
    tilt_max: float = math.radians(45.0)  # MPC_TILTMAX_AIR
    xy_vel_max: float = 12.0  # MPC_XY_VEL_MAX, m/s
    z_vel_max_up: float = 3.0  # MPC_Z_VEL_MAX_UP, m/s
    z_vel_max_down: float = 1.5  # MPC_Z_VEL_MAX_DN, m/s


@dataclass(frozen=True, slots=True)
class OutputGains:
    """Motor thrust -> PWM (PX4 THR_MDL_FAC, PWM_MAIN_MIN/MAX/DIS)."""

    # Fitted to the plant's steady thrust against ESC duty over the whole
    # speed range (tests/test_control_mixer.py measures it).
    thrust_model_factor: float = 0.78  # THR_MDL_FAC
    pwm_min: float = 1000.0  # PWM_MAIN_MIN, us at zero thrust: the ESC's zero duty
    pwm_max: float = 2000.0  # PWM_MAIN_MAX, us at full thrust
    pwm_disarmed: float = 900.0  # PWM_MAIN_DIS, us: below the ESC's range, motors stopped
