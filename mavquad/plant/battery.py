"""Battery: open-circuit voltage against state of charge, internal resistance.

The terminal voltage sags with the current drawn: V = V_oc(soc) - R_int I.
The current is what the ESCs draw (an ideal ESC draws duty x motor current)
plus the avionics, and it depends on V itself; `terminal_voltage` solves that
loop in closed form.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def state_of_charge(charge_used, capacity_coulomb):
    soc = 1.0 - charge_used / capacity_coulomb
    return 0.0 if soc < 0.0 else (1.0 if soc > 1.0 else soc)


@njit(cache=True)
def open_circuit_voltage(soc, cells, soc_points, cell_volts):
    return cells * np.interp(soc, soc_points, cell_volts)


@njit(cache=True)
def terminal_voltage(v_oc, r_int, i_avionics, sum_duty2_over_r, sum_duty_emf_over_r):
    """Solve V = V_oc - R_int (sum_k d_k (d_k V - emf_k) / R + I_av) for V."""
    return (v_oc - r_int * (i_avionics - sum_duty_emf_over_r)) / (1.0 + r_int * sum_duty2_over_r)
