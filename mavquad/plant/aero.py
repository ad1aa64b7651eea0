"""Body aerodynamics: seed 000's linear friction plus quadratic drag, per body axis."""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def body_drag(v_air_body, lin, quad):
    """Drag force (N, body frame) on one axis for the air-relative body velocity component."""
    return -(lin + quad * abs(v_air_body)) * v_air_body
