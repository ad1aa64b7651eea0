"""Body-rate control: rate setpoint -> normalised torque setpoint (PX4 RateControl).

Per axis (body FRD roll, pitch, yaw):

    torque = P e + I(integral of e) - D d(rate)/dt + FF rate_sp,   e = rate_sp - rate

The derivative acts on the measured rate, not on the error, so that a
setpoint step gives no kick; it passes a first-order low-pass. The integral
is clamped, and it is frozen in a direction in which the mixer reports the
axis saturated, so it cannot wind up against a limit the motors cannot pass.
"""

from __future__ import annotations

import math

from .gains import RateGains

Vec3 = tuple[float, float, float]
Flags3 = tuple[bool, bool, bool]

_NOT_SATURATED: Flags3 = (False, False, False)


class RateController:
    def __init__(self, gains: RateGains = RateGains()):
        self.gains = gains
        g = gains
        # Plain attributes: update() runs at 500 Hz and should not chase the dataclass.
        self._p = (g.roll_p, g.pitch_p, g.yaw_p)
        self._i = (g.roll_i, g.pitch_i, g.yaw_i)
        self._d = (g.roll_d, g.pitch_d, g.yaw_d)
        self._ff = (g.roll_ff, g.pitch_ff, g.yaw_ff)
        self._i_lim = (g.roll_integrator_limit, g.pitch_integrator_limit, g.yaw_integrator_limit)
        self._tau_d = 1.0 / (2.0 * math.pi * g.derivative_cutoff)
        self._limit = g.torque_limit
        self.reset()

    def reset(self) -> None:
        """Forget the integral and the derivative history (on arming, or while landed)."""
        self.integral: Vec3 = (0.0, 0.0, 0.0)  # normalised torque
        self.angular_acceleration: Vec3 = (0.0, 0.0, 0.0)  # rad/s^2, filtered, body FRD
        self._last_rates: Vec3 | None = None

    def update(
        self,
        rates: Vec3,
        rates_sp: Vec3,
        dt: float,
        saturated_positive: Flags3 = _NOT_SATURATED,
        saturated_negative: Flags3 = _NOT_SATURATED,
    ) -> Vec3:
        """Torque setpoint (normalised, [-limit, limit] per axis) from body rates and their setpoint (rad/s).

        The saturation flags are the mixer's from its previous output: True where it
        could not give that axis all the positive (negative) torque asked.
        """
        p0, p1, p2 = rates
        s0, s1, s2 = rates_sp
        e0, e1, e2 = s0 - p0, s1 - p1, s2 - p2

        last = self._last_rates
        a0, a1, a2 = self.angular_acceleration
        if last is not None:
            alpha = dt / (dt + self._tau_d)
            k = alpha / dt
            a0 += k * (p0 - last[0]) - alpha * a0
            a1 += k * (p1 - last[1]) - alpha * a1
            a2 += k * (p2 - last[2]) - alpha * a2
            self.angular_acceleration = (a0, a1, a2)
        self._last_rates = rates

        kp, ki, kd, ff, lim = self._p, self._i, self._d, self._ff, self._limit
        i0, i1, i2 = self.integral
        t0 = kp[0] * e0 + i0 - kd[0] * a0 + ff[0] * s0
        t1 = kp[1] * e1 + i1 - kd[1] * a1 + ff[1] * s1
        t2 = kp[2] * e2 + i2 - kd[2] * a2 + ff[2] * s2

        # Integrate only errors that do not push further into a saturation.
        sp, sn, il = saturated_positive, saturated_negative, self._i_lim
        if not ((sp[0] and e0 > 0.0) or (sn[0] and e0 < 0.0)):
            i0 = min(il[0], max(-il[0], i0 + ki[0] * e0 * dt))
        if not ((sp[1] and e1 > 0.0) or (sn[1] and e1 < 0.0)):
            i1 = min(il[1], max(-il[1], i1 + ki[1] * e1 * dt))
        if not ((sp[2] and e2 > 0.0) or (sn[2] and e2 < 0.0)):
            i2 = min(il[2], max(-il[2], i2 + ki[2] * e2 * dt))
        self.integral = (i0, i1, i2)

        return (
            lim if t0 > lim else (-lim if t0 < -lim else t0),
            lim if t1 > lim else (-lim if t1 < -lim else t1),
            lim if t2 > lim else (-lim if t2 < -lim else t2),
        )
