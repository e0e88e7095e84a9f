"""The golden quarter car of the IRI (Sayers 1995, ASTM E1926) and its exact discretisation.

Parameters per unit sprung mass: tyre k1 = 653 1/s^2, suspension k2 = 63.3 1/s^2, mass ratio
mu = 0.15, damping c = 6.0 1/s, at 80 km/h. Input: profile slope smoothed by a 250 mm moving
average; IRI = mean |z_s' - z_u'| in m/km.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

K1, K2, MU, C = 653.0, 63.3, 0.15, 6.0
SPEED_M_S = 80.0 / 3.6
MOVING_AVERAGE_M = 0.25
INIT_LENGTH_M = 11.0

A = np.array(
    [
        [0.0, 1.0, 0.0, 0.0],
        [-K2, -C, K2, C],
        [0.0, 0.0, 0.0, 1.0],
        [K2 / MU, C / MU, -(K1 + K2) / MU, -C / MU],
    ]
)
B = np.array([0.0, 0.0, 0.0, K1 / MU])


def transition(spacing_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(ST, PR): exact state transition over one sample, slope held constant (Sayers)."""
    dt = spacing_m / SPEED_M_S
    st = expm(A * dt)
    pr = np.linalg.solve(A, (st - np.eye(4)) @ B)
    return st, pr


def relative_velocity_response(n: np.ndarray) -> np.ndarray:
    """|(z_s' - z_u') / height| of the golden car to a height sinusoid of n cycles/m [1/m]."""
    s = 2j * np.pi * np.asarray(n, dtype=float) * SPEED_M_S
    a11, a12 = s**2 + C * s + K2, -(C * s + K2)
    a22 = MU * s**2 + C * s + K2 + K1
    det = a11 * a22 - a12 * a12
    z_s, z_u = -a12 * K1 / det, a11 * K1 / det
    return np.abs(s * (z_s - z_u) / SPEED_M_S)


def moving_average_gain(n: np.ndarray) -> np.ndarray:
    """Gain of the 250 mm moving average at n cycles/m."""
    return np.abs(np.sinc(np.asarray(n, dtype=float) * MOVING_AVERAGE_M))
