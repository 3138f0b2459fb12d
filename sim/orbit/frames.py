"""Frames: classical elements to ECI, and the LVLH (Hill / RSW) frame of a reference orbit.

LVLH (SPEC section 2): ``x`` radial outward, ``z`` along the orbit angular momentum, ``y = z x x``
(along-track, V-bar). ``R`` maps LVLH components to ECI: ``v_eci = R @ v_lvlh``.
"""

from __future__ import annotations

import numpy as np

from sim.constants import MU_EARTH


def elements_to_state(
    semi_major_axis: float,
    eccentricity: float,
    inclination: float,
    raan: float,
    argument_of_perigee: float,
    true_anomaly: float,
    mu: float = MU_EARTH,
) -> tuple[np.ndarray, np.ndarray]:
    """ECI position [m] and velocity [m/s] from classical elements (angles in radians).

    Vallado, *Fundamentals of Astrodynamics*, algorithm 10 (COE2RV).
    """
    p = semi_major_axis * (1.0 - eccentricity**2)
    cos_nu, sin_nu = np.cos(true_anomaly), np.sin(true_anomaly)
    r_pqw = p / (1.0 + eccentricity * cos_nu) * np.array([cos_nu, sin_nu, 0.0])
    v_pqw = np.sqrt(mu / p) * np.array([-sin_nu, eccentricity + cos_nu, 0.0])
    rotation = _rot3(-raan) @ _rot1(-inclination) @ _rot3(-argument_of_perigee)
    return rotation @ r_pqw, rotation @ v_pqw


def _rot1(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])


def _rot3(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


def lvlh_frames(position: np.ndarray, velocity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """LVLH rotation matrices and angular velocities along a reference trajectory.

    Parameters
    ----------
    position, velocity : (..., 3) arrays
        ECI state of the reference (the chaser) [m], [m/s].

    Returns
    -------
    rotation : (..., 3, 3) array
        Columns are the LVLH unit vectors x, y, z in ECI.
    omega : (..., 3) array
        Angular velocity of the frame, ``h / r^2`` in ECI [rad/s] (exact for a Keplerian reference; the
        out-of-plane rate that J2 adds, ~1e-6 of it, is neglected in the conversion of velocities only).
    """
    r = np.asarray(position, dtype=float)
    v = np.asarray(velocity, dtype=float)
    h = np.cross(r, v)
    x_hat = r / np.linalg.norm(r, axis=-1, keepdims=True)
    z_hat = h / np.linalg.norm(h, axis=-1, keepdims=True)
    y_hat = np.cross(z_hat, x_hat)
    rotation = np.stack([x_hat, y_hat, z_hat], axis=-1)
    omega = h / np.sum(r * r, axis=-1, keepdims=True)
    return rotation, omega


def lvlh_to_eci_relative(
    rotation: np.ndarray, omega: np.ndarray, r_lvlh: np.ndarray, v_lvlh: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Relative LVLH state of points to their relative ECI state (``rho = R r``, ``rho' = R (v + w x r)``).

    ``omega`` is the frame rate in ECI; its LVLH components are ``R^T omega``.
    """
    omega_lvlh = rotation.T @ omega
    rho = r_lvlh @ rotation.T
    rho_dot = (v_lvlh + np.cross(omega_lvlh, r_lvlh)) @ rotation.T
    return rho, rho_dot


def eci_relative_to_lvlh(
    rotation: np.ndarray, omega: np.ndarray, rho: np.ndarray, rho_dot: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray | None]:
    """Inverse of :func:`lvlh_to_eci_relative`, batched over a leading time axis.

    rotation (T, 3, 3), omega (T, 3), rho and rho_dot (T, ..., 3) -> LVLH position (and velocity).
    """
    rot = np.asarray(rotation)
    r_lvlh = np.einsum("tji,t...j->t...i", rot, rho)
    if rho_dot is None:
        return r_lvlh, None
    omega_lvlh = np.einsum("tji,tj->ti", rot, omega)
    shape = (rot.shape[0],) + (1,) * (r_lvlh.ndim - 2) + (3,)
    v_lvlh = np.einsum("tji,t...j->t...i", rot, rho_dot) - np.cross(omega_lvlh.reshape(shape), r_lvlh)
    return r_lvlh, v_lvlh
