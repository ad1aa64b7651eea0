"""Propeller aerodynamics: thrust T = k_f W^2 and drag torque Q = k_m W^2 (seed 002)."""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def thrust(k_f, w):
    """Thrust along the rotor axis, N. Signed so that a reversed rotor pulls the other way."""
    return k_f * w * abs(w)


@njit(cache=True)
def drag_torque(k_m, w):
    """Aerodynamic torque opposing the rotor's spin, N m."""
    return k_m * w * abs(w)
