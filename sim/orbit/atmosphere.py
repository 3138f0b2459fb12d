"""Exponential atmosphere (Vallado, *Fundamentals of Astrodynamics*, 4th ed., table 8-4).

``rho(h) = rho_0 exp(-(h - h_0) / H)`` with the base altitude ``h_0`` the largest tabulated altitude not
above ``h``. Altitude is taken over a spherical Earth of radius R_E.
"""

import numpy as np

from sim.jit import njit

# base altitude h_0 [m], nominal density rho_0 [kg/m^3], scale height H [m]
TABLE = np.array(
    [
        (0e3, 1.225, 7.249e3),
        (25e3, 3.899e-2, 6.349e3),
        (30e3, 1.774e-2, 6.682e3),
        (40e3, 3.972e-3, 7.554e3),
        (50e3, 1.057e-3, 8.382e3),
        (60e3, 3.206e-4, 7.714e3),
        (70e3, 8.770e-5, 6.549e3),
        (80e3, 1.905e-5, 5.799e3),
        (90e3, 3.396e-6, 5.382e3),
        (100e3, 5.297e-7, 5.877e3),
        (110e3, 9.661e-8, 7.263e3),
        (120e3, 2.438e-8, 9.473e3),
        (130e3, 8.484e-9, 12.636e3),
        (140e3, 3.845e-9, 16.149e3),
        (150e3, 2.070e-9, 22.523e3),
        (180e3, 5.464e-10, 29.740e3),
        (200e3, 2.789e-10, 37.105e3),
        (250e3, 7.248e-11, 45.546e3),
        (300e3, 2.418e-11, 53.628e3),
        (350e3, 9.518e-12, 53.298e3),
        (400e3, 3.725e-12, 58.515e3),
        (450e3, 1.585e-12, 60.828e3),
        (500e3, 6.967e-13, 63.822e3),
        (600e3, 1.454e-13, 71.835e3),
        (700e3, 3.614e-14, 88.667e3),
        (800e3, 1.170e-14, 124.64e3),
        (900e3, 5.245e-15, 181.05e3),
        (1000e3, 3.019e-15, 268.00e3),
    ]
)


@njit(cache=True)
def density(altitude: float, table: np.ndarray = TABLE) -> float:
    """Mass density of the atmosphere [kg/m^3] at ``altitude`` [m] (0 below ground is clamped to 0 m)."""
    h = max(altitude, 0.0)
    row = 0
    for k in range(table.shape[0]):
        if table[k, 0] <= h:
            row = k
    return table[row, 1] * np.exp(-(h - table[row, 0]) / table[row, 2])
