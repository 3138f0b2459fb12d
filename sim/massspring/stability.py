"""Step selection of the mass-spring engine: stability of each integrator with the cables' damping, and the
a-priori accuracy rule.

Every cable is a Kelvin-Voigt spring whose damping is proportional to its stiffness (c = alpha k, the same
alpha = c / k for every segment of the net), so the linearised net ``M x'' + alpha K x' + K x = 0`` has the
undamped modes of ``M^-1 K`` with, for a mode of angular frequency omega, the damping ratio
``zeta(omega) = alpha omega / 2``: the stiffest modes are the most damped, and a cable with zeta = 0.75 has
an overdamped highest mode whose eigenvalue ``-omega (zeta + sqrt(zeta^2 - 1))`` lies far out on the negative
real axis, where RK4 is stable only up to |h lambda| = 2.785 (2.83 on the imaginary axis). The step limit is
found by testing the integrator's own one-step map on the damped modes up to ``omega_max`` (a Gershgorin
bound of the net's highest frequency), so it holds for any damping, segment count and mesh.
"""

from __future__ import annotations

import functools
import math

import numpy as np

MODE_SAMPLES = np.geomspace(0.02, 1.0, 24)
"""Mode frequencies tested, as fractions of omega_max [-]."""

_Y = np.geomspace(1e-6, 6.0, 1600)
"""Candidate steps h omega_max [-], 1 % apart (the limit found is the last stable one, so at most 1 % low)."""


def highest_mode(
    mass: np.ndarray, springs: np.ndarray, stiffness: np.ndarray, damping: np.ndarray
) -> tuple[float, float]:
    """(omega_max [rad/s], zeta_top [-]): a Gershgorin upper bound of the net's highest angular frequency,
    omega_max^2 <= max_i sum_j k_ij (1/m_i + 1/m_j), and the damping ratio of that mode, alpha omega_max / 2
    with alpha the largest c / k of the springs [s]."""
    if springs.shape[0] == 0:
        return 0.0, 0.0
    i, j = springs[:, 0], springs[:, 1]
    coupling = stiffness * (1.0 / mass[i] + 1.0 / mass[j])
    row = np.zeros(mass.size)
    np.add.at(row, i, coupling)
    np.add.at(row, j, coupling)
    omega_max = float(np.sqrt(row.max()))
    alpha = float(np.max(damping / np.maximum(stiffness, 1e-300)))
    return omega_max, 0.5 * alpha * omega_max


def _rk4_radius(z: np.ndarray) -> np.ndarray:
    return np.abs(1.0 + z + z * z / 2.0 + z**3 / 6.0 + z**4 / 24.0)


def _verlet_radius(y: np.ndarray, omega: float, zeta: float) -> np.ndarray:
    """Spectral radius of the kernel's velocity-Verlet step (damping at the predicted velocity v + h a) on
    x'' = -omega^2 x - 2 zeta omega x', for steps h = y (omega_max = 1), state (x, v, a)."""
    h = y[:, None, None]
    w2, c = omega * omega, 2.0 * zeta * omega
    step = np.zeros((y.size, 3, 3))
    for column in range(3):
        x, v, a = (np.eye(3)[column][k] for k in range(3))
        v_half = v + 0.5 * h[:, 0, 0] * a
        x1 = x + h[:, 0, 0] * v_half
        a1 = -w2 * x1 - c * (v_half + 0.5 * h[:, 0, 0] * a)
        v1 = v_half + 0.5 * h[:, 0, 0] * a1
        step[:, 0, column], step[:, 1, column], step[:, 2, column] = x1, v1, a1
    return np.max(np.abs(np.linalg.eigvals(step)), axis=1)


@functools.lru_cache(maxsize=4096)
def stable_step_factor(integrator: str, zeta_top: float) -> float:
    """Largest h omega_max [-] for which every damped mode (omega = s omega_max, zeta = s zeta_top, s in
    (0, 1]) stays stable with ``integrator`` (the first step at which a mode's spectral radius passes 1)."""
    limit = math.inf
    for s in MODE_SAMPLES:
        zeta = s * zeta_top
        if integrator == "rk4":
            root = np.sqrt(complex(zeta * zeta - 1.0))
            radius = np.maximum(_rk4_radius(_Y * s * (-zeta + root)), _rk4_radius(_Y * s * (-zeta - root)))
        else:
            radius = _verlet_radius(_Y, s, zeta)
        unstable = np.flatnonzero(radius > 1.0 + 1e-12)
        if unstable.size:
            limit = min(limit, float(_Y[unstable[0] - 1]) if unstable[0] > 0 else 0.0)
    return limit


ACCURACY_ENERGY_TARGET = 0.015
"""Energy-balance error the a-priori step aims at [-]: the baseline's (zeta = 0.1) keeps today's 1e-4 s, whose
metrics are within 0.16 % of a 4x smaller step; lightly damped nets get shorter steps."""

ACCURACY_RULE = {"rk4": (2.0e-4, 4.0, 0.0043), "verlet": (4.0e-3, 2.0, 0.0043)}
"""Calibration of the a-priori step: the energy-balance error of a run grows as E = K y^p / (zeta_top + z0)
with y = h omega_max (the numerical dissipation of the unresolved cable modes against their physical damping).
RK4: fitted on the baseline net (11 x 11, kevlar 1 mm) at zeta = 0, 0.02 and 0.1 and steps 1e-4 to 2.5e-5 s
(E = 0.397, 0.045, 0.0044 at zeta = 0; 0.081, 0.0042 at zeta = 0.02; 0.0074 at zeta = 0.1 and 1e-4 s).
Verlet (second order, its energy error oscillates rather than drifts): the same form with p = 2."""


def accurate_step_factor(integrator: str, zeta_top: float) -> float:
    """h omega_max [-] of the a-priori accuracy rule (``ACCURACY_RULE``) for ``ACCURACY_ENERGY_TARGET``."""
    k, p, z0 = ACCURACY_RULE[integrator]
    return (ACCURACY_ENERGY_TARGET * (zeta_top + z0) / k) ** (1.0 / p)
