"""Arrays of the lumped-mass net: point masses, tension-only springs and their initial state."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.net import bullet_velocities, folded_knot_positions, net_topology
from sim.scenario import Scenario


@dataclass(frozen=True)
class MassSpringModel:
    """The net as point masses joined by Kelvin-Voigt springs.

    Nodes are the N*N knots first, then the interior points of the cables (``segments_per_cable - 1`` per
    cable), *segment-major*: the first interior point of every cable, then the second of every cable, and so
    on. Springs are the cable segments, segment-major as well: the first segment of every cable, then the
    second... With a cable's points numbered cable by cable, consecutive springs belong to one cable and no
    two of them have the same end offset, so :func:`sim.massspring.kernel.cable_layout` found no runs: each
    spring took a run of its own, padded to 8 lanes (5 x 5 net, 3 segments: 64.6 us per RK4 step against
    9.8 us with 1 segment; see docs/simulation.md). Segment-major, each segment index of the cables along
    one direction forms one run, or one per row of knots where the knots skip a row's end.

    Attributes (SI units)
    ---------------------
    mass : (n,) node masses [kg]
    springs : (s, 2) node indices of each spring
    rest_length : (s,) unstretched length [m]
    stiffness : (s,) axial stiffness E A / l [N/m]
    damping : (s,) Kelvin-Voigt coefficient [N s/m]
    ballistic : (n,) Cd A / m of each node [m^2/kg]
    reflective : (n,) Cr A / m of each node [m^2/kg]
    bullets : (4,) node indices of the corner bullets, cyclic order
    polylines : (C, segments + 1) node indices along each cable, knot to knot
    position, velocity : (n, 3) initial LVLH state [m], [m/s]
    """

    mass: np.ndarray
    springs: np.ndarray
    rest_length: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    ballistic: np.ndarray
    reflective: np.ndarray
    bullets: np.ndarray
    polylines: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    axial_rigidity: float
    """E A [N], to turn tensions into strains."""


def build_mass_spring(scenario: Scenario) -> MassSpringModel:
    """Lumped masses per SPEC section 4: corner = m_b, edge knot = 3/2 rho A l0, interior knot = 2 rho A l0.

    With ``segments_per_cable = n > 1`` each cable is cut into n springs of length l0 / n, with n - 1
    interior points of mass rho A l0 / n; each knot keeps half of each attached segment. The springs keep
    the material's Kelvin-Voigt law: stiffness and damping both scale as 1 / length (``n k``, ``n c``), so the
    cable as a whole has the same k and c as the unrefined one.
    """
    net = scenario.net
    topology = net_topology(net.knots_per_side)
    segments = net.segments_per_cable
    knot_count = topology.knot_count
    cable_count = topology.cables.shape[0]
    interior_per_cable = segments - 1
    node_count = knot_count + cable_count * interior_per_cable

    segment_length = net.mesh_length / segments
    segment_mass = net.cable_mass / segments

    knot_positions = folded_knot_positions(scenario)
    position = np.zeros((node_count, 3))
    position[:knot_count] = knot_positions

    polylines = np.empty((cable_count, segments + 1), dtype=np.int64)
    polylines[:, 0] = topology.cables[:, 0]
    polylines[:, -1] = topology.cables[:, 1]
    if interior_per_cable:
        interior = knot_count + np.arange(cable_count * interior_per_cable).reshape(interior_per_cable, cable_count).T
        polylines[:, 1:-1] = interior
        fractions = np.arange(1, segments) / segments
        start = knot_positions[topology.cables[:, 0]]
        end = knot_positions[topology.cables[:, 1]]
        position[interior] = start[:, None, :] + fractions[None, :, None] * (end - start)[:, None, :]

    springs = np.stack([polylines[:, :-1].T.ravel(), polylines[:, 1:].T.ravel()], axis=1)
    spring_count = springs.shape[0]

    # Each node carries half of every segment attached to it; corners carry the bullet alone (SPEC 4).
    mass = np.zeros(node_count)
    np.add.at(mass, springs.ravel(), 0.5 * segment_mass)
    mass[topology.corners] = scenario.bullets.mass

    cable_length_share = np.zeros(node_count)
    np.add.at(cable_length_share, springs.ravel(), 0.5 * segment_length)
    area = net.cable_diameter * cable_length_share
    drag_area = net.drag_coefficient * area
    srp_area = net.reflectivity * area
    drag_area[topology.corners] += scenario.bullets.drag_coefficient * scenario.bullets.drag_area
    srp_area[topology.corners] += scenario.bullets.reflectivity * scenario.bullets.drag_area

    velocity = np.zeros((node_count, 3))
    velocity[topology.corners] = bullet_velocities(scenario, topology, knot_positions)

    return MassSpringModel(
        mass=mass,
        springs=springs,
        rest_length=np.full(spring_count, segment_length),
        stiffness=np.full(spring_count, net.cable_stiffness * segments),
        damping=np.full(spring_count, net.cable_damping * segments),
        ballistic=drag_area / mass,
        reflective=srp_area / mass,
        bullets=topology.corners.copy(),
        polylines=polylines,
        position=position,
        velocity=velocity,
        axial_rigidity=net.material.youngs_modulus * net.cable_area,
    )


def max_stable_step(model: MassSpringModel, integrator: str = "rk4") -> float:
    """Largest step [s] that keeps the taut net stable with ``integrator``, damping included
    (:mod:`sim.massspring.stability`)."""
    from sim.massspring.stability import highest_mode, stable_step_factor

    omega_max, zeta_top = highest_mode(model.mass, model.springs, model.stiffness, model.damping)
    if omega_max == 0.0:
        return np.inf
    return stable_step_factor(integrator, float(f"{zeta_top:.4g}")) / omega_max
