"""The net's topology and folded initial state, shared by both engines (SPEC sections 3 and 6).

Knot ``(i, j)`` has index ``i * N + j``; ``i`` runs along LVLH ``x`` (radial) and ``j`` along ``z``
(orbit normal), so the net's plane is perpendicular to the travelling direction ``+-y`` (V-bar).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.scenario import Scenario


@dataclass(frozen=True)
class NetTopology:
    """Knots and cables of an N x N net.

    Attributes
    ----------
    knots_per_side : int
    cables : (C, 2) int array
        Knot indices at the two ends of each cable; first all cables along ``i``, then along ``j``.
    corners : (4,) int array
        Corner knots in cyclic order, so that corners 0-2 and 1-3 are the two diagonals.
    """

    knots_per_side: int
    cables: np.ndarray
    corners: np.ndarray

    @property
    def knot_count(self) -> int:
        return self.knots_per_side**2

    def cables_per_knot(self) -> np.ndarray:
        """Number of cables attached to each knot (2 at corners, 3 on edges, 4 inside) [-]."""
        return np.bincount(self.cables.ravel(), minlength=self.knot_count)


def net_topology(knots_per_side: int) -> NetTopology:
    n = knots_per_side
    index = np.arange(n * n).reshape(n, n)
    along_i = np.stack([index[:-1, :].ravel(), index[1:, :].ravel()], axis=1)
    along_j = np.stack([index[:, :-1].ravel(), index[:, 1:].ravel()], axis=1)
    corners = np.array([index[0, 0], index[n - 1, 0], index[n - 1, n - 1], index[0, n - 1]])
    return NetTopology(n, np.concatenate([along_i, along_j]), corners)


def travelling_direction(scenario: Scenario) -> np.ndarray:
    """Unit vector from chaser to target in LVLH: ``+y`` or ``-y`` (V-bar)."""
    sign = 1.0 if scenario.approach.direction == "+v_bar" else -1.0
    return np.array([0.0, sign, 0.0])


def target_centre_at_shot(scenario: Scenario) -> np.ndarray:
    """LVLH position [m] of the target's centre at the shot (a scenario with a target): ``approach.target_distance``
    along the travelling direction plus ``target.offset``."""
    return scenario.approach.target_distance * travelling_direction(scenario) + np.asarray(scenario.target.offset)


def folded_knot_positions(scenario: Scenario) -> np.ndarray:
    """(N*N, 3) LVLH knot positions [m] of the folded net: the square grid shrunk by the compression factor,
    centred on the net-gun exit, in the plane perpendicular to the travelling direction."""
    n = scenario.net.knots_per_side
    spacing = scenario.net.initial_compression * scenario.net.mesh_length
    offsets = (np.arange(n) - (n - 1) / 2.0) * spacing
    grid_i, grid_j = np.meshgrid(offsets, offsets, indexing="ij")
    positions = np.zeros((n * n, 3))
    positions[:, 0] = grid_i.ravel()
    positions[:, 2] = grid_j.ravel()
    return positions + np.asarray(scenario.approach.net_gun_offset, dtype=float)


def bullet_velocities(scenario: Scenario, topology: NetTopology, knot_positions: np.ndarray) -> np.ndarray:
    """(4, 3) LVLH velocities [m/s] of the corner bullets: ``v (cos(theta) t + sin(theta) n_k)``,
    ``n_k`` the outward unit vector of corner k's diagonal."""
    theta = np.radians(scenario.bullets.shooting_angle)
    forward = travelling_direction(scenario)
    centre = knot_positions.mean(axis=0)
    outward = knot_positions[topology.corners] - centre
    outward -= np.outer(outward @ forward, forward)
    outward /= np.linalg.norm(outward, axis=1, keepdims=True)
    velocities = scenario.bullets.speed * (np.cos(theta) * forward + np.sin(theta) * outward)
    in_plane, out_of_plane = scenario.approach.pointing_in_plane, scenario.approach.pointing_out_of_plane
    if in_plane or out_of_plane:  # (skipped at zero so that the default path is unchanged to the bit)
        velocities = velocities @ pointing_rotation(in_plane, out_of_plane).T
    return velocities


def pointing_rotation(in_plane: float, out_of_plane: float) -> np.ndarray:
    """LVLH rotation of the net gun's pointing error: about z by ``in_plane`` then about x by
    ``out_of_plane`` [deg]."""
    a, b = np.radians(in_plane), np.radians(out_of_plane)
    about_z = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    about_x = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(b), -np.sin(b)], [0.0, np.sin(b), np.cos(b)]])
    return about_x @ about_z
