"""Discretisation of the net into ANCF cable elements, shared coordinates and the folded initial state.

Coordinates
-----------
The unknowns are 3-vectors ``q`` (V, 3): positions [m] and slopes ``dr/dx`` [-]. In order:

1. the positions of the N*N knots (knot ``(i, j)`` at index ``i N + j``, as in :mod:`sim.net`);
2. the positions of the interior nodes of each cable (``elements_per_cable - 1`` per cable, cable by
   cable, from its first knot to its second);
3. the slopes.

Joining (the choice SPEC section 5 asks to document)
-----------------------------------------------------
- *Positions are shared* wherever elements meet: at a knot by all the cables attached to it (two at a
  corner, three on an edge, four inside), and at an interior node by the two elements of the cable. No
  constraint equations are needed; a shared coordinate is the Lagrange-multiplier joint of the paper
  solved exactly.
- *Slopes are independent per cable end at every knot*: the four cables leave a knot along +-x and +-y and
  keep turning independently as the net opens, so one slope cannot serve them; the knot is a frictionless
  pin joint, the cable ends rotate freely about it (the knots of a real net transmit no moment either).
- *Along a cable the slope is shared* (C1 continuity, one slope per interior node), except at the fold,
  the cable's mid-point node when ``elements_per_cable`` is even, where each element end has its own slope
  (a hinge), because the folded start has a cusp there (the direction jumps by nearly 180 deg).
  With an odd number of elements the middle element spans the fold and rounds it off: its ends lie on the
  two folded halves with their slopes, and it starts slack (compressed), so it stores no energy.

Folded initial state (SPEC section 6)
-------------------------------------
Knots on the compressed square grid of :func:`sim.net.folded_knot_positions`. Each cable of length l0
between knots a distance ``s l0`` apart is folded at its centre: its mid-point is displaced by
``h = sqrt((l0/2)^2 - (s l0/2)^2)`` against the travelling direction (into the canister, behind the net's
plane), so that each half keeps its unstretched length; the nodes sit on the two straight halves at their
arc-length stations, with unit slopes along the halves. Everything is at rest relative to the chaser except
the four bullets.

Mass and external forces
------------------------
The consistent mass matrix ``sum_e int rho A S^T S dx`` plus each bullet's mass on its corner knot's
position (the bullet is a point mass rigidly attached at the knot), so the total mass is exactly
``net_mass + 4 m_b``. The environment's forces (differential gravity, J2, drag, SRP) are lumped onto the
position coordinates: node ``i`` carries half of each attached element's mass and cross-section, as in the
mass-spring engine, and ``F_i = m_i a_env(r_i, r_i')``; the slope coordinates get none (the lumped rule
keeps the total force and moment of a uniform field exact and drops a moment of order ``rho A L^2 / 12``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from sim.ancf.element import element_bending_matrix, element_mass_matrix, quadrature, shape_functions
from sim.ancf.linalg import BlockPattern, minimum_degree, symbolic
from sim.net import bullet_velocities, folded_knot_positions, net_topology, travelling_direction
from sim.scenario import Scenario

POINTS_PER_ELEMENT = 4
"""Snapshot points per element (the element's first end and 3 interior stations) [-]."""


@dataclass(frozen=True)
class AncfModel:
    """The net as ANCF cable elements (SI units throughout).

    Attributes
    ----------
    elements : (E, 4) int, coordinate vectors [r1, r1x, r2, r2x] of each element, cable by cable
    element_length : L = l0 / elements_per_cable [m]
    position_count : number of position vectors (knots and interior nodes) [-]
    mass_matrix : (V, V) scipy CSR, scalar consistent mass (the full matrix is ``kron(M, I3)``) [kg, kg m, kg m^2]
    element_mass : (4, 4) scalar element mass matrix
    bending_matrix : (4, 4) scalar element bending stiffness ``int E I S_xx^T S_xx dx`` (zeros without bending)
    translation_weight : (V,) ``M u`` for the rigid translation ``u`` (1 on positions, 0 on slopes): the
        momentum is ``sum_v w_v q'_v`` and the first moment ``sum_v w_v q_v`` [kg, kg m]
    lumped_mass : (P,) mass lumped on each position vector, for the external forces [kg]
    ballistic, reflective : (P,) Cd A / m and Cr A / m of each position vector [m^2/kg]
    bullets : (4,) position vectors of the bullets, cyclic order; bullet_mass : m_b [kg]
    weight, ds, dds : quadrature table (:func:`sim.ancf.element.quadrature`)
    axial_rigidity : E A [N]; strain_rate_coefficient : c_a = c l0 [N s]; bending_stiffness : E I [N m^2]
    tension_only : bool
    pattern : block sparsity pattern of the mass and Newton matrices
    point_elements : (Q,) element of each interior snapshot point; point_shape : (Q, 4) its shape functions
    polylines : (C, elements_per_cable * POINTS_PER_ELEMENT + 1) indices into the snapshot points
    position, velocity : (V, 3) initial LVLH coordinates and rates
    """

    elements: np.ndarray
    element_length: float
    position_count: int
    mass_matrix: sp.csr_matrix
    element_mass: np.ndarray
    bending_matrix: np.ndarray
    translation_weight: np.ndarray
    lumped_mass: np.ndarray
    ballistic: np.ndarray
    reflective: np.ndarray
    bullets: np.ndarray
    bullet_mass: float
    weight: np.ndarray
    ds: np.ndarray
    dds: np.ndarray
    axial_rigidity: float
    strain_rate_coefficient: float
    bending_stiffness: float
    tension_only: bool
    pattern: BlockPattern
    knot_count: int
    point_elements: np.ndarray
    point_shape: np.ndarray
    polylines: np.ndarray
    position: np.ndarray
    velocity: np.ndarray

    @property
    def vector_count(self) -> int:
        return self.position.shape[0]

    @property
    def total_mass(self) -> float:
        return float(self.translation_weight[: self.position_count].sum())


def _cable_layout(cables: np.ndarray, knot_count: int, per_cable: int):
    """Vector indices of every element (E, 4) and the private vectors of each cable in chain order."""
    cable_count = cables.shape[0]
    interior = per_cable - 1
    cusp = per_cable // 2 if per_cable % 2 == 0 else -1
    next_vector = knot_count + cable_count * interior
    elements = np.empty((cable_count * per_cable, 4), dtype=np.int64)
    private: list[list[int]] = []
    for c in range(cable_count):
        nodes = [int(cables[c, 0])]
        nodes += [knot_count + c * interior + k for k in range(interior)]
        nodes.append(int(cables[c, 1]))
        # Slope of each element end: left[k], right[k] for element k.
        left = [0] * per_cable
        right = [0] * per_cable
        left[0] = next_vector
        next_vector += 1
        for j in range(1, per_cable):
            right[j - 1] = next_vector
            next_vector += 1
            if j == cusp:
                left[j] = next_vector
                next_vector += 1
            else:
                left[j] = right[j - 1]
        right[per_cable - 1] = next_vector
        next_vector += 1
        chain: list[int] = []
        for k in range(per_cable):
            elements[c * per_cable + k] = (nodes[k], left[k], nodes[k + 1], right[k])
            for vector in (left[k], nodes[k + 1], right[k]):
                if vector >= knot_count and vector not in chain:
                    chain.append(vector)
        private.append(chain)
    return elements, private, next_vector


def _folded_cable(start, end, length, fold_direction, stations):
    """Positions and unit slopes on a cable folded at its centre, at arc lengths ``stations`` [m].

    Returns (positions (S, 3), slope before, slope after): the slope of the first and second half.
    """
    chord = end - start
    half_chord = 0.5 * np.linalg.norm(chord)
    height = np.sqrt(max((0.5 * length) ** 2 - half_chord**2, 0.0))
    cusp = 0.5 * (start + end) + height * fold_direction
    first = (cusp - start) / (0.5 * length)
    second = (end - cusp) / (0.5 * length)
    points = np.where(
        (stations <= 0.5 * length)[:, None],
        start + stations[:, None] * first,
        cusp + (stations - 0.5 * length)[:, None] * second,
    )
    return points, first, second


def build_ancf(scenario: Scenario) -> AncfModel:
    """The ANCF net of ``scenario`` (see the module docstring for the joining and folding rules)."""
    net = scenario.net
    options = scenario.ancf
    per_cable = options.elements_per_cable
    topology = net_topology(net.knots_per_side)
    knot_count = topology.knot_count
    cables = topology.cables
    cable_count = cables.shape[0]
    length = net.mesh_length / per_cable
    line_density = net.material.density * net.cable_area

    elements, private, vector_count = _cable_layout(cables, knot_count, per_cable)
    position_count = knot_count + cable_count * (per_cable - 1)

    # Folded initial state.
    knots = folded_knot_positions(scenario)
    fold_direction = -travelling_direction(scenario)
    q = np.zeros((vector_count, 3))
    q[:knot_count] = knots
    stations = np.arange(per_cable + 1) * length
    for c in range(cable_count):
        start, end = knots[cables[c, 0]], knots[cables[c, 1]]
        points, first, second = _folded_cable(start, end, net.mesh_length, fold_direction, stations)
        for k in range(per_cable):
            r1, s1, r2, s2 = elements[c * per_cable + k]
            if k > 0:
                q[r1] = points[k]
            # An element lies on the first half if it ends at or before the fold, on the second if it starts
            # at or after it; the middle element of an odd count has one slope on each half.
            q[s1] = first if stations[k] < 0.5 * net.mesh_length - 1e-12 else second
            q[s2] = first if stations[k + 1] <= 0.5 * net.mesh_length + 1e-12 else second
    velocity = np.zeros_like(q)
    velocity[topology.corners] = bullet_velocities(scenario, topology, knots)

    # Mass matrix: elements plus the bullets on their knots.
    element_mass = element_mass_matrix(length, line_density)
    rows = np.repeat(elements, 4, axis=1).ravel()
    cols = np.tile(elements, (1, 4)).ravel()
    data = np.tile(element_mass.ravel(), elements.shape[0])
    mass_matrix = sp.coo_matrix((data, (rows, cols)), shape=(vector_count, vector_count)).tocsr()
    mass_matrix = (mass_matrix + sp.csr_matrix(
        (np.full(4, scenario.bullets.mass), (topology.corners, topology.corners)), shape=mass_matrix.shape
    )).tocsr()
    translation = np.zeros(vector_count)
    translation[:position_count] = 1.0
    translation_weight = mass_matrix @ translation

    # Lumped shares for the external forces, as in the mass-spring engine.
    lumped_mass = np.zeros(position_count)
    length_share = np.zeros(position_count)
    np.add.at(lumped_mass, elements[:, [0, 2]].ravel(), 0.5 * line_density * length)
    np.add.at(length_share, elements[:, [0, 2]].ravel(), 0.5 * length)
    lumped_mass[topology.corners] += scenario.bullets.mass
    area = net.cable_diameter * length_share
    drag_area = net.drag_coefficient * area
    srp_area = net.reflectivity * area
    drag_area[topology.corners] += scenario.bullets.drag_coefficient * scenario.bullets.drag_area
    srp_area[topology.corners] += scenario.bullets.reflectivity * scenario.bullets.drag_area

    # Elimination order: minimum degree (each cable's private vectors go first, then the knot grid).
    pattern = symbolic(vector_count, elements, minimum_degree(vector_count, elements))

    weight, ds, dds = quadrature(options.gauss_points, length)[1:]
    bending_stiffness = net.material.youngs_modulus * np.pi * net.cable_diameter**4 / 64.0 if options.bending else 0.0

    # Snapshot points: the knots, then per cable the interior stations of its elements.
    fractions = np.arange(POINTS_PER_ELEMENT) / POINTS_PER_ELEMENT
    station_shape = shape_functions(fractions, length)  # (POINTS_PER_ELEMENT, 4)
    point_elements, point_shape = [], []
    polylines = np.empty((cable_count, per_cable * POINTS_PER_ELEMENT + 1), dtype=np.int64)
    next_point = knot_count
    for c in range(cable_count):
        line = [int(cables[c, 0])]
        for k in range(per_cable):
            for p in range(POINTS_PER_ELEMENT):
                if k == 0 and p == 0:
                    continue
                point_elements.append(c * per_cable + k)
                point_shape.append(station_shape[p])
                line.append(next_point)
                next_point += 1
        line.append(int(cables[c, 1]))
        polylines[c] = line

    return AncfModel(
        elements=elements,
        element_length=length,
        position_count=position_count,
        mass_matrix=mass_matrix,
        element_mass=element_mass,
        bending_matrix=element_bending_matrix(length, bending_stiffness),
        translation_weight=translation_weight,
        lumped_mass=lumped_mass,
        ballistic=drag_area / lumped_mass,
        reflective=srp_area / lumped_mass,
        bullets=topology.corners.copy(),
        bullet_mass=scenario.bullets.mass,
        weight=weight,
        ds=ds,
        dds=dds,
        axial_rigidity=net.material.youngs_modulus * net.cable_area,
        strain_rate_coefficient=net.cable_damping * net.mesh_length,
        bending_stiffness=bending_stiffness,
        tension_only=options.tension_only,
        pattern=pattern,
        knot_count=knot_count,
        point_elements=np.asarray(point_elements, dtype=np.int64),
        point_shape=np.asarray(point_shape, dtype=float).reshape(-1, 4),
        polylines=polylines,
        position=q,
        velocity=velocity,
    )
