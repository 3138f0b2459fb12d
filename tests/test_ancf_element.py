"""Element-level checks of the ANCF cable element against analytic values (SPEC section 5)."""

import numpy as np
import pytest
from scipy.optimize import fsolve

from sim.ancf import linalg
from sim.ancf.element import (
    add_tangent,
    element_mass_matrix,
    internal_forces,
    quadrature,
    strain_energy,
)
from sim.ancf.engine import mass_blocks
from sim.ancf.model import build_ancf
from sim.scenario import Scenario

LENGTH = 0.5  # element length [m]
EA = 1.0e5  # axial rigidity [N]
CA = 2.0  # strain-rate coefficient [N s]
ELEMENT = np.array([[0, 1, 2, 3]])


def forces(q, v=None, tension_only=False, width=0.0, bending=0.0, points=5):
    _, weight, ds, dds = quadrature(points, LENGTH)
    v = np.zeros_like(q) if v is None else v
    out = np.zeros_like(q)
    flags = [np.zeros((1, points), dtype=np.int64) for _ in range(4)]
    internal_forces(q, v, ELEMENT, weight, ds, dds, EA, CA, bending, tension_only, out, *flags[:3], 0, flags[3], width)
    return out


def energy(q, tension_only=False, width=0.0, bending=0.0, points=5):
    _, weight, ds, dds = quadrature(points, LENGTH)
    return strain_energy(q, ELEMENT, weight, ds, dds, EA, bending, tension_only, width)


def straight(stretch=1.0, rotation=None, offset=None):
    rotation = np.eye(3) if rotation is None else rotation
    offset = np.zeros(3) if offset is None else offset
    axis = rotation @ np.array([1.0, 0.0, 0.0])
    return np.array([offset, stretch * axis, offset + stretch * LENGTH * axis, stretch * axis])


def random_rotation(rng):
    q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    return q * np.sign(np.linalg.det(q))


def test_mass_matrix_is_the_textbook_one_and_integrates_to_the_element_mass():
    line_density = 1.44e3 * 7.85e-7  # rho A of 1 mm Kevlar [kg/m]
    mass = element_mass_matrix(LENGTH, line_density)
    ell = LENGTH
    textbook = line_density * ell / 420.0 * np.array(
        [[156, 22 * ell, 54, -13 * ell], [22 * ell, 4 * ell**2, 13 * ell, -3 * ell**2],
         [54, 13 * ell, 156, -22 * ell], [-13 * ell, -3 * ell**2, -22 * ell, 4 * ell**2]]
    )
    np.testing.assert_allclose(mass, textbook, rtol=1e-13, atol=1e-20)
    translation = np.array([1.0, 0.0, 1.0, 0.0])  # unit rigid translation: positions move, slopes do not
    assert translation @ mass @ translation == pytest.approx(line_density * ell, rel=1e-13)


def test_mass_matrix_moves_rigidly():
    """Kinetic energy of a rigid translation and of a rigid spin about the element's centre."""
    rng = np.random.default_rng(3)
    line_density = 2.0
    mass = np.kron(element_mass_matrix(LENGTH, line_density), np.eye(3))
    m = line_density * LENGTH
    rotation = random_rotation(rng)
    q = straight(rotation=rotation, offset=rng.standard_normal(3))
    velocity = rng.standard_normal(3)
    translation = np.array([velocity, np.zeros(3), velocity, np.zeros(3)]).ravel()
    assert 0.5 * translation @ mass @ translation == pytest.approx(0.5 * m * velocity @ velocity, rel=1e-12)
    # Spin with rate omega about an axis through the centre, perpendicular to the element.
    centre = 0.5 * (q[0] + q[2])
    omega = 3.0 * rotation @ np.array([0.0, 0.0, 1.0])
    spin = np.array([np.cross(omega, q[0] - centre), np.cross(omega, q[1]), np.cross(omega, q[2] - centre),
                     np.cross(omega, q[3])]).ravel()
    inertia = m * LENGTH**2 / 12.0
    assert 0.5 * spin @ mass @ spin == pytest.approx(0.5 * inertia * 9.0, rel=1e-12)


def test_static_stretch_elongates_by_f_l_over_ea():
    """One element, first end pinned, an axial force F on the second end.

    Green-Lagrange strain: the equilibrium stretch solves ``E A (lambda^2 - 1) lambda / 2 = F`` (the cable's
    tension is ``sigma |r_x|``); it differs from the engineering ``F / (E A)`` at second order,
    ``lambda - 1 = f - 3/2 f^2 + O(f^3)`` with ``f = F / (E A)``. Checked: the solved elongation equals the
    exact Green-Lagrange value to 1e-9 relative, and ``F L / (E A)`` to within ``2 f`` relative.
    """
    force = 100.0  # [N]
    f = force / EA
    load = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, force, 0.0, 0.0, 0.0, 0.0, 0.0])

    def residual(free):
        q = np.concatenate([np.zeros(3), free]).reshape(4, 3)
        return (forces(q) - load.reshape(4, 3)).ravel()[3:]

    guess = straight().ravel()[3:] + 1e-4
    solution = fsolve(residual, guess, xtol=1e-14)
    q = np.concatenate([np.zeros(3), solution]).reshape(4, 3)
    elongation = np.linalg.norm(q[2] - q[0]) - LENGTH
    stretch = np.roots([1.0, 0.0, -1.0, -2.0 * f])
    stretch = float(np.real(stretch[np.argmin(np.abs(stretch - 1.0))]))
    assert elongation == pytest.approx((stretch - 1.0) * LENGTH, rel=1e-9)
    assert elongation == pytest.approx(force * LENGTH / EA, rel=2.0 * f)
    # The tension-only law gives the same in tension (sharp kink, width 0).
    q_tension = q.copy()
    np.testing.assert_allclose(forces(q_tension, tension_only=True), forces(q), rtol=1e-12, atol=1e-9)


def test_strain_free_rigid_motion_gives_zero_elastic_force():
    rng = np.random.default_rng(7)
    for _ in range(5):
        rotation = random_rotation(rng)
        q = straight(rotation=rotation, offset=10.0 * rng.standard_normal(3))
        omega = rng.standard_normal(3)
        translation = rng.standard_normal(3)
        v = np.array([translation + np.cross(omega, q[0]), np.cross(omega, q[1]), translation + np.cross(omega, q[2]),
                      np.cross(omega, q[3])])
        for bending in (0.0, 0.3):
            f = forces(q, v, tension_only=False, bending=bending)
            # Forces of a 1e-3 strain are ~1e2 N: round-off only.
            assert np.max(np.abs(f)) < 1e-8


def test_forces_are_frame_indifferent_and_sum_to_zero():
    rng = np.random.default_rng(11)
    q = straight(stretch=1.002) + 0.05 * rng.standard_normal((4, 3))
    v = rng.standard_normal((4, 3))
    f = forces(q, v)
    np.testing.assert_allclose(f[0] + f[2], 0.0, atol=1e-9 * np.abs(f).max())  # pairwise: no net force
    rotation = random_rotation(rng)
    offset = rng.standard_normal(3)
    q_rot = q @ rotation.T
    q_rot[[0, 2]] += offset
    f_rot = forces(q_rot, v @ rotation.T)
    np.testing.assert_allclose(f_rot, f @ rotation.T, rtol=1e-9, atol=1e-9 * np.abs(f).max())


@pytest.mark.parametrize("tension_only, width, bending", [(False, 0.0, 0.0), (True, 2e-6, 0.0), (False, 0.0, 0.5)])
def test_elastic_forces_are_the_gradient_of_the_strain_energy(tension_only, width, bending):
    """Central differences of the energy (step 1e-7) against the forces, at a random stretched state."""
    rng = np.random.default_rng(5)
    q = straight(stretch=1.003) + 0.02 * rng.standard_normal((4, 3))
    f = forces(q, tension_only=tension_only, width=width, bending=bending)
    h = 1e-7
    gradient = np.zeros_like(q)
    for i in range(4):
        for k in range(3):
            up, down = q.copy(), q.copy()
            up[i, k] += h
            down[i, k] -= h
            args = dict(tension_only=tension_only, width=width, bending=bending)
            gradient[i, k] = (energy(up, **args) - energy(down, **args)) / (2 * h)
    # Central differences: error ~ h^2 U''' plus round-off U eps / h (~1e-6 N here).
    np.testing.assert_allclose(f, gradient, rtol=1e-6, atol=1e-5)


def test_tension_only_cable_neither_pushes_nor_damps_when_slack():
    q = straight(stretch=0.99)
    v = np.random.default_rng(2).standard_normal((4, 3))
    assert np.all(forces(q, v, tension_only=True, width=2e-6) == 0.0)
    assert np.max(np.abs(forces(q, v, tension_only=False))) > 1.0


def test_block_cholesky_solves_the_mass_matrix_of_the_default_net():
    model = build_ancf(Scenario(engine="ancf"))
    pattern = model.pattern
    diag, off = mass_blocks(model)
    assert linalg.factor(diag, off, pattern.col_ptr, pattern.update_ptr, pattern.update_target, pattern.column_buffer())
    rhs = np.random.default_rng(0).standard_normal((pattern.size, 3))
    out, work = np.empty_like(rhs), np.empty_like(rhs)
    linalg.solve(diag, off, pattern.col_ptr, pattern.row_index, pattern.rank, rhs, out, work)
    np.testing.assert_allclose(model.mass_matrix @ out, rhs, rtol=1e-9, atol=1e-9)
    # Total mass: cables plus bullets.
    scenario = Scenario(engine="ancf")
    assert model.total_mass == pytest.approx(scenario.net.net_mass + 4 * scenario.bullets.mass, rel=1e-12)


def test_folded_initial_state_is_strain_free_with_unstretched_halves():
    scenario = Scenario(engine="ancf")
    model = build_ancf(scenario)
    _, weight, ds, dds = model.weight, model.weight, model.ds, model.dds
    assert strain_energy(model.position, model.elements, weight, ds, dds, model.axial_rigidity, 0.0, False, 0.0) < 1e-12
    # Each half of every cable keeps the unstretched length l0 / 2: knot to cusp.
    first = model.elements[0::2]
    half = np.linalg.norm(model.position[first[:, 2]] - model.position[first[:, 0]], axis=1)
    np.testing.assert_allclose(half, 0.5 * scenario.net.mesh_length, rtol=1e-12)


def test_newton_matrix_assembly_and_factor_match_the_dense_jacobian():
    """``M + dq K + dv C`` assembled by ``add_tangent`` into the minimum-degree block pattern and factored:
    it equals the dense matrix built from central differences of the internal forces (linear law,
    every point taut: a uniformly stretched, slightly perturbed 3 x 3 net; with ``v = 0`` the omitted
    non-symmetric damping term vanishes), and its factor solves it."""
    model = build_ancf(Scenario(engine="ancf").with_overrides({"net.knots_per_side": 3, "ancf.tension_only": False}))
    pattern = model.pattern
    rng = np.random.default_rng(3)
    q = model.position * 1.002 + 1e-5 * rng.standard_normal(model.position.shape)
    v = np.zeros_like(q)
    n, points = q.shape[0], model.weight.size
    flags = [np.zeros((model.elements.shape[0], points), dtype=np.int64) for _ in range(4)]
    active, held, flip_count, in_matrix = flags

    def force(q_, v_):
        out = np.zeros_like(q_)
        internal_forces(q_, v_, model.elements, model.weight, model.ds, model.dds, model.axial_rigidity,
                        model.strain_rate_coefficient, 0.0, False, out, active, held, flip_count, 0, in_matrix, 0.0)
        return out.ravel()

    force(q, v)  # sets ``active``
    assert np.all(active == 1)
    dq, dv = 1.25e-9, 7.5e-5
    dense = np.kron(model.mass_matrix.toarray(), np.eye(3))
    h = 1e-7
    for j in range(3 * n):
        step = np.zeros(3 * n)
        step[j] = h
        dense[:, j] += dq * (force(q + step.reshape(n, 3), v) - force(q - step.reshape(n, 3), v)) / (2 * h)
        dense[:, j] += dv * (force(q, v + step.reshape(n, 3)) - force(q, v - step.reshape(n, 3))) / (2 * h)
    diag, off = mass_blocks(model)
    add_tangent(q, v, model.elements, model.weight, model.ds, model.axial_rigidity, model.strain_rate_coefficient,
                False, 0.0, dq, dv, active, pattern.slots, diag, off, in_matrix, 0.0,
                np.zeros((model.weight.size, 7)))
    assert np.all(in_matrix == 1)
    assembled = _dense(pattern, diag, off)
    np.testing.assert_allclose(assembled, dense, rtol=0.0, atol=1e-8 * np.abs(dense).max())
    assert linalg.factor(diag, off, pattern.col_ptr, pattern.update_ptr, pattern.update_target, pattern.column_buffer())
    rhs = rng.standard_normal((n, 3))
    out, work = np.empty_like(rhs), np.empty_like(rhs)
    linalg.solve(diag, off, pattern.col_ptr, pattern.row_index, pattern.rank, rhs, out, work)
    np.testing.assert_allclose(assembled @ out.ravel(), rhs.ravel(), rtol=1e-9, atol=1e-9)


def _dense(pattern, diag, off):
    """The symmetric matrix of block storage (diag, off) in natural order, dense (3 V, 3 V)."""
    n = pattern.size
    dense = np.zeros((3 * n, 3 * n))
    for r in range(n):
        i = pattern.order[r]
        dense[3 * i:3 * i + 3, 3 * i:3 * i + 3] = diag[r]
    for k in range(n):
        j = pattern.order[k]
        for p in range(pattern.col_ptr[k], pattern.col_ptr[k + 1]):
            i = pattern.order[pattern.row_index[p]]
            dense[3 * i:3 * i + 3, 3 * j:3 * j + 3] = off[p]
            dense[3 * j:3 * j + 3, 3 * i:3 * i + 3] = off[p].T
    return dense


def test_minimum_degree_order_is_a_permutation_with_less_fill_than_chains_then_knots():
    model = build_ancf(Scenario(engine="ancf"))
    order = linalg.minimum_degree(model.pattern.size, model.elements)
    assert np.array_equal(np.sort(order), np.arange(model.pattern.size))
    # The private vectors (interior positions and slopes) in index order, then the knots by rows.
    private = list(range(model.knot_count, model.pattern.size))
    chain = linalg.symbolic(model.pattern.size, model.elements, np.array(private + list(range(model.knot_count))))
    assert model.pattern.update_a.size < 0.5 * chain.update_a.size


def test_block_factor_is_the_dense_cholesky_factor_of_a_newton_matrix():
    """The block Cholesky of a Newton matrix of the default net (every point taut, so every element block is
    filled) equals numpy's dense Cholesky factor of the same matrix in elimination order, block by block."""
    model = build_ancf(Scenario(engine="ancf"))
    pattern = model.pattern
    rng = np.random.default_rng(5)
    q = model.position * 1.001 + 1e-4 * rng.standard_normal(model.position.shape)
    v = 1e-2 * rng.standard_normal(q.shape)
    active = np.ones((model.elements.shape[0], model.weight.size), dtype=np.int64)
    in_matrix = np.zeros_like(active)
    diag, off = mass_blocks(model)
    add_tangent(q, v, model.elements, model.weight, model.ds, model.axial_rigidity, model.strain_rate_coefficient,
                True, 2e-6, 1.25e-9, 7.5e-5, active, pattern.slots, diag, off, in_matrix, 0.0,
                np.zeros((model.weight.size, 7)))
    matrix = _dense(pattern, diag, off)
    permutation = (3 * pattern.order[:, None] + np.arange(3)).ravel()
    dense = np.linalg.cholesky(matrix[np.ix_(permutation, permutation)])
    assert linalg.factor(diag, off, pattern.col_ptr, pattern.update_ptr, pattern.update_target, pattern.column_buffer())
    tolerance = 1e-12 * np.abs(dense).max()
    for k in range(pattern.size):
        np.testing.assert_allclose(np.tril(diag[k]), dense[3 * k:3 * k + 3, 3 * k:3 * k + 3], rtol=0, atol=tolerance)
        for p in range(pattern.col_ptr[k], pattern.col_ptr[k + 1]):
            j = pattern.row_index[p]
            np.testing.assert_allclose(off[p], dense[3 * j:3 * j + 3, 3 * k:3 * k + 3], rtol=0, atol=tolerance)
    # The factor's pattern holds every nonzero of the dense factor (no fill is missed).
    stored = np.zeros((pattern.size, pattern.size), dtype=bool)
    stored[np.arange(pattern.size), np.arange(pattern.size)] = True
    for k in range(pattern.size):
        stored[pattern.row_index[pattern.col_ptr[k]:pattern.col_ptr[k + 1]], k] = True
    block_norm = np.abs(dense.reshape(pattern.size, 3, pattern.size, 3)).max(axis=(1, 3))
    assert block_norm[~stored].max() == 0.0
