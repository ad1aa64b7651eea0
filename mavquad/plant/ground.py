"""Ground contact: a flat, rigid, high-friction ground at z = 0 (NED, home level).

A vehicle that reaches the ground stops there: no sinking, sliding or
bouncing. While it rests, it is held level at its heading, and it lifts off
as soon as the net force points up. The vertical speed at each touchdown is
recorded.
"""

from __future__ import annotations

import math

from numba import njit

# Contact record layout
ON_GROUND, TOUCHDOWN_SPEED, TOUCHDOWNS = 0, 1, 2
CONTACT_SIZE = 3


@njit(cache=True)
def resolve_contact(x, contact, north_before, east_before):
    """Apply the ground constraint to state x in place; update the contact record.

    north_before, east_before: the horizontal position before the step, where a
    vehicle that was already resting stays (static friction holds it).
    """
    if x[2] < 0.0:  # above the ground (NED z down)
        contact[ON_GROUND] = 0.0
        return
    if contact[ON_GROUND] == 0.0:
        contact[TOUCHDOWN_SPEED] = x[5]
        contact[TOUCHDOWNS] += 1.0
    else:
        x[0] = north_before
        x[1] = east_before
    contact[ON_GROUND] = 1.0
    x[2] = 0.0
    for i in range(3, 6):
        x[i] = 0.0
    for i in range(10, 13):
        x[i] = 0.0
    qw, qx, qy, qz = x[6], x[7], x[8], x[9]
    yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    x[6] = math.cos(0.5 * yaw)
    x[7] = 0.0
    x[8] = 0.0
    x[9] = math.sin(0.5 * yaw)
