"""ESC + DC motor + reduction gear (seed 000's motor chain).

PWM pulse -> duty -> ESC output voltage (battery voltage x duty) -> brushless
DC motor (back-EMF and torque constant Ke = Kt, winding resistance, friction,
armature inertia; winding inductance neglected: its ~0.1 ms time constant is
far below the 1 ms step) -> gear of ratio N -> propeller speed W.

Motor shaft speed is N W; the propeller's drag torque Q reaches the motor
shaft divided by N; the propeller inertia reaches it divided by N^2.
"""

from __future__ import annotations

from numba import njit


def pwm_to_duty(pwm_us: float, pwm_min: float, pwm_max: float) -> float:
    """ESC throttle in [0, 1] for a pulse width in microseconds."""
    duty = (pwm_us - pwm_min) / (pwm_max - pwm_min)
    return 0.0 if duty < 0.0 else (1.0 if duty > 1.0 else duty)


@njit(cache=True)
def winding_current(duty, driven, v_batt, omega_motor, ke, resistance):
    """Motor current (A). An undriven motor (zero throttle or failed) is open circuit."""
    if not driven or duty <= 0.0:
        return 0.0
    return (duty * v_batt - ke * omega_motor) / resistance


@njit(cache=True)
def friction_torque(omega_motor, coulomb, viscous):
    """Bearing and iron losses on the motor shaft (N m). tanh keeps RK4 smooth through 0."""
    return coulomb * _tanh_fast(omega_motor * 0.1) + viscous * omega_motor


@njit(cache=True)
def _tanh_fast(a):
    if a > 20.0:
        return 1.0
    if a < -20.0:
        return -1.0
    e = 2.718281828459045 ** (2.0 * a)
    return (e - 1.0) / (e + 1.0)


@njit(cache=True)
def propeller_acceleration(motor_torque, friction, prop_drag, gear, j_motor, j_prop):
    """dW/dt of the propeller: the shaft balance (J_m + J_p/N^2) N dW/dt = tau_m - tau_f - Q/N."""
    j_shaft = j_motor + j_prop / (gear * gear)
    return (motor_torque - friction - prop_drag / gear) / (j_shaft * gear)
