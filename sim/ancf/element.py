"""The low-order ANCF cable element (Gerstmayr & Shabana 2006) and its compiled force kernels.

An element of unstretched length ``L`` [m] carries twelve coordinates ``e = [r1, r1x, r2, r2x]``: the
positions of its two ends [m] and the global slopes ``dr/dx`` there [-]. Inside it
``r(x) = S(xi) e`` with the cubic Hermite shape functions (SPEC section 5)

    S1 = 1 - 3 xi^2 + 2 xi^3,  S2 = L (xi - 2 xi^2 + xi^3),  S3 = 3 xi^2 - 2 xi^3,  S4 = L (-xi^2 + xi^3),

``xi = x / L``. Each shape function multiplies a 3-vector, so every element matrix is a 4 x 4 scalar matrix
times the 3 x 3 identity (mass, bending) or a sum of 4 x 4 scalars times 3 x 3 blocks (axial tangent).

Physics
-------
- Mass matrix ``M = int rho A S^T S dx`` (constant), by Gauss quadrature (exact for the degree-6 integrand
  with 4 or more points); it equals the textbook ``rho A L / 420 [156, 22L, 54, -13L; ...]``.
- Axial Green-Lagrange strain ``eps = (r_x . r_x - 1) / 2`` and its rate ``eps' = r_x . r_x'``.
- Axial force (second Piola-Kirchhoff, per unit reference length) ``sigma = E A eps + c_a eps'`` [N], the
  Kelvin-Voigt law. ``c_a`` [N s] is the strain-rate coefficient; ``c_a = c l0`` reproduces the mass-spring
  cable ``T = k (r - l0) + c r'`` with ``k = E A / l0`` (``eps ~ (r - l0) / l0``).
- Tension-only (default): like the mass-spring cable, ``sigma = max(E A eps + c_a eps', 0)`` where
  ``eps > 0`` and ``sigma = 0`` where ``eps <= 0``: a slack cable neither pushes nor damps. The kink at
  ``eps = 0`` may be rounded over a tiny strain width (:func:`axial_law`) so that Newton iterations settle.
- Generalised internal forces ``Q_k = int sigma S_k' r_x dx`` (``S_k' = dS_k/dx``), the gradient of
  ``U = 1/2 int E A eps^2 dx`` plus the damping forces. The cable's physical tension is ``sigma |r_x|`` and
  its engineering strain ``|r_x| - 1``; those are what is reported.
- Optional bending (``E I``, ``I = pi d^4 / 64``) with the simplified curvature ``kappa ~ r_xx``:
  ``U_b = 1/2 int E I r_xx . r_xx dx``, a constant stiffness, exact for inextensible cables and accurate to
  O(strain) for the small strains of a fibre cable. It is invariant under rigid motion, like the axial
  energy.

All integrals use Gauss-Legendre quadrature on ``xi in [0, 1]``; the table of shape-function derivatives at
the Gauss points is computed once (:func:`quadrature`), as every element of a net has the same length.
"""

from __future__ import annotations

import numpy as np

from sim.jit import njit

SKIP_SLOT = -(1 << 40)
"""Marker in a slot table for a block that is not stored (upper triangle)."""


@njit(cache=True)
def axial_law(eps, rate, axial_rigidity, strain_rate_coefficient, tension_only, width):
    """Axial force of one quadrature point and its derivatives.

    Linear Kelvin-Voigt ``sigma = E A eps + c_a eps'`` unless ``tension_only``; then the tension-only law
    with its kink at ``eps = 0`` rounded over ``0 < eps < width`` (C1: ``E A eps^2 / (2 width)`` and the
    damping gated by ``eps / width`` there, ``E A (eps - width / 2) + c_a eps'`` beyond), and the total
    clipped at zero (a cable never pushes). ``width = 0`` is the sharp law of the mass-spring cable.

    Returns (sigma [N], its elastic part [N], d sigma / d eps [N], d sigma / d eps' [N s]).
    """
    if not tension_only:
        return axial_rigidity * eps + strain_rate_coefficient * rate, axial_rigidity * eps, axial_rigidity, (
            strain_rate_coefficient
        )
    if eps <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    if eps < width:
        gate = eps / width
        elastic = axial_rigidity * 0.5 * eps * gate
        stiffness = axial_rigidity * gate + strain_rate_coefficient * rate / width
    else:
        gate = 1.0
        elastic = axial_rigidity * (eps - 0.5 * width)
        stiffness = axial_rigidity
    sigma = elastic + strain_rate_coefficient * rate * gate
    if sigma <= 0.0:
        return 0.0, elastic, 0.0, 0.0
    return sigma, elastic, stiffness, strain_rate_coefficient * gate


@njit(cache=True)
def axial_energy(eps, axial_rigidity, tension_only, width):
    """Elastic energy per unit length of :func:`axial_law` [J/m]."""
    if not tension_only:
        return 0.5 * axial_rigidity * eps * eps
    if eps <= 0.0:
        return 0.0
    if eps < width:
        return axial_rigidity * eps**3 / (6.0 * width)
    return axial_rigidity * (0.5 * eps * eps - 0.5 * width * eps + width * width / 6.0)


def shape_functions(xi: np.ndarray, length: float) -> np.ndarray:
    """Cubic Hermite shape functions S1..S4 at ``xi`` (any shape) -> (..., 4) [-, m, -, m]."""
    xi = np.asarray(xi, dtype=float)
    return np.stack(
        [
            1.0 - 3.0 * xi**2 + 2.0 * xi**3,
            length * (xi - 2.0 * xi**2 + xi**3),
            3.0 * xi**2 - 2.0 * xi**3,
            length * (-(xi**2) + xi**3),
        ],
        axis=-1,
    )


def shape_derivatives(xi: np.ndarray, length: float) -> np.ndarray:
    """dS/dx at ``xi`` -> (..., 4) [1/m, -, 1/m, -]."""
    xi = np.asarray(xi, dtype=float)
    return np.stack(
        [
            (-6.0 * xi + 6.0 * xi**2) / length,
            1.0 - 4.0 * xi + 3.0 * xi**2,
            (6.0 * xi - 6.0 * xi**2) / length,
            -2.0 * xi + 3.0 * xi**2,
        ],
        axis=-1,
    )


def shape_second_derivatives(xi: np.ndarray, length: float) -> np.ndarray:
    """d2S/dx2 at ``xi`` -> (..., 4) [1/m^2, 1/m, 1/m^2, 1/m]."""
    xi = np.asarray(xi, dtype=float)
    return np.stack(
        [
            (-6.0 + 12.0 * xi) / length**2,
            (-4.0 + 6.0 * xi) / length,
            (6.0 - 12.0 * xi) / length**2,
            (-2.0 + 6.0 * xi) / length,
        ],
        axis=-1,
    )


def quadrature(points: int, length: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Gauss-Legendre rule on one element.

    Returns
    -------
    xi : (G,) abscissae in [0, 1]
    weight : (G,) weights times the element length, so that ``sum(weight * f) ~ int f dx`` [m]
    ds : (G, 4) shape-function first derivatives dS/dx at the points
    dds : (G, 4) second derivatives d2S/dx2 at the points
    """
    x, w = np.polynomial.legendre.leggauss(points)
    xi = 0.5 * (x + 1.0)
    weight = 0.5 * w * length
    return xi, weight, shape_derivatives(xi, length), shape_second_derivatives(xi, length)


def element_mass_matrix(length: float, line_density: float, points: int = 4) -> np.ndarray:
    """Scalar 4 x 4 consistent mass matrix ``int rho A S^T S dx`` of one element [kg, kg m, kg m^2].

    ``line_density`` is rho A [kg/m]; the full 12 x 12 matrix is ``kron(result, I3)``.
    """
    x, w = np.polynomial.legendre.leggauss(max(points, 4))
    xi = 0.5 * (x + 1.0)
    s = shape_functions(xi, length)
    return line_density * np.einsum("g,gi,gj->ij", 0.5 * w * length, s, s)


def element_bending_matrix(length: float, bending_stiffness: float) -> np.ndarray:
    """Scalar 4 x 4 bending stiffness ``int E I S_xx^T S_xx dx`` [N m, N m^2, N m^3 by entry].

    ``bending_stiffness`` is E I [N m^2]; the integrand is quadratic, so two Gauss points are exact.
    """
    _, weight, _, dds = quadrature(2, length)
    return bending_stiffness * np.einsum("g,gi,gj->ij", weight, dds, dds)


@njit(cache=True)
def internal_forces(
    q, v, elements, weight, ds, dds, axial_rigidity, strain_rate_coefficient, bending_stiffness, tension_only,
    force, active, held, flip_count, hold_after, in_matrix, width,
):
    """Generalised internal forces of all elements, overwriting ``force`` (V, 3).

    Parameters
    ----------
    q, v : (V, 3) coordinates (positions [m] and slopes [-]) and their rates
    elements : (E, 4) int, the coordinate vectors [r1, r1x, r2, r2x] of each element
    weight, ds, dds : quadrature table of :func:`quadrature`
    axial_rigidity : E A [N]
    strain_rate_coefficient : c_a [N s]
    bending_stiffness : E I [N m^2] (0 switches bending off)
    tension_only : bool
    force : (V, 3) out, ``dU/de`` plus damping forces [N for positions, N m for slopes]
    active : (E, G) in/out, 1 where the axial force is carried (its tangent is not zero) or the point has
        just been held (it carries force from the next evaluation on), else 0; its previous value is compared
        to count flips
    held : (E, G) int in/out, 1 where the tension-only switch is suspended (the point follows the linear
        law, see :mod:`sim.ancf.kernel`); all zeros for the plain law
    flip_count : (E, G) int in/out, flips of ``active`` counted per point
    hold_after : a point is held once it has flipped this many times (0: never)
    in_matrix : (E, G) int, 1 where the current Newton matrix holds the point's stiffness
    width : rounding of the tension-only kink (:func:`axial_law`) [-]

    Returns
    -------
    (dissipated power [W], largest tension sigma |r_x| [N], largest engineering strain |r_x| - 1 [-],
    number of points stiffer than E A / 2 whose stiffness the Newton matrix lacks)
    """
    force[:, :] = 0.0
    gauss = weight.shape[0]
    dissipated = 0.0
    largest_tension = 0.0
    largest_strain = 0.0
    flips = 0
    for e in range(elements.shape[0]):
        i0 = elements[e, 0]
        i1 = elements[e, 1]
        i2 = elements[e, 2]
        i3 = elements[e, 3]
        for g in range(gauss):
            d0 = ds[g, 0]
            d1 = ds[g, 1]
            d2 = ds[g, 2]
            d3 = ds[g, 3]
            rx0 = d0 * q[i0, 0] + d1 * q[i1, 0] + d2 * q[i2, 0] + d3 * q[i3, 0]
            rx1 = d0 * q[i0, 1] + d1 * q[i1, 1] + d2 * q[i2, 1] + d3 * q[i3, 1]
            rx2 = d0 * q[i0, 2] + d1 * q[i1, 2] + d2 * q[i2, 2] + d3 * q[i3, 2]
            vx0 = d0 * v[i0, 0] + d1 * v[i1, 0] + d2 * v[i2, 0] + d3 * v[i3, 0]
            vx1 = d0 * v[i0, 1] + d1 * v[i1, 1] + d2 * v[i2, 1] + d3 * v[i3, 1]
            vx2 = d0 * v[i0, 2] + d1 * v[i1, 2] + d2 * v[i2, 2] + d3 * v[i3, 2]
            stretch2 = rx0 * rx0 + rx1 * rx1 + rx2 * rx2
            eps = 0.5 * (stretch2 - 1.0)
            rate = rx0 * vx0 + rx1 * vx1 + rx2 * vx2
            sigma, elastic, stiffness, _ = axial_law(
                eps, rate, axial_rigidity, strain_rate_coefficient, tension_only and held[e, g] == 0, width
            )
            is_active = 1 if sigma > 0.0 or (not tension_only or held[e, g] == 1) else 0
            # A point inside the rounded kink is soft; only one stiffer than E A / 2 needs a new matrix.
            if in_matrix[e, g] == 0 and stiffness > 0.5 * axial_rigidity:
                flips += 1
            if is_active != active[e, g]:
                active[e, g] = is_active
                flip_count[e, g] += 1
                if hold_after > 0 and flip_count[e, g] >= hold_after:
                    # Held on the linear law, it carries force from the next evaluation on: flagged active now,
                    # so that a Newton matrix built at this iterate holds its stiffness (else the next
                    # evaluation finds it missing and forces another factorisation; issue 13: 6.05 -> 5.32
                    # factorisations per step on the default deployment).
                    held[e, g] = 1
                    active[e, g] = 1
            w = weight[g]
            dissipated += w * (sigma - elastic) * rate
            stretch = np.sqrt(stretch2)
            largest_tension = max(largest_tension, sigma * stretch)
            largest_strain = max(largest_strain, stretch - 1.0)
            if sigma != 0.0:
                s = w * sigma
                f0 = s * rx0
                f1 = s * rx1
                f2 = s * rx2
                force[i0, 0] += d0 * f0
                force[i0, 1] += d0 * f1
                force[i0, 2] += d0 * f2
                force[i1, 0] += d1 * f0
                force[i1, 1] += d1 * f1
                force[i1, 2] += d1 * f2
                force[i2, 0] += d2 * f0
                force[i2, 1] += d2 * f1
                force[i2, 2] += d2 * f2
                force[i3, 0] += d3 * f0
                force[i3, 1] += d3 * f1
                force[i3, 2] += d3 * f2
            if bending_stiffness > 0.0:
                b0 = dds[g, 0]
                b1 = dds[g, 1]
                b2 = dds[g, 2]
                b3 = dds[g, 3]
                for k in range(3):
                    rxx = b0 * q[i0, k] + b1 * q[i1, k] + b2 * q[i2, k] + b3 * q[i3, k]
                    f = w * bending_stiffness * rxx
                    force[i0, k] += b0 * f
                    force[i1, k] += b1 * f
                    force[i2, k] += b2 * f
                    force[i3, k] += b3 * f
    return dissipated, largest_tension, largest_strain, flips


@njit(cache=True)
def strain_energy(q, elements, weight, ds, dds, axial_rigidity, bending_stiffness, tension_only, width):
    """Elastic energy ``1/2 int (E A eps^2 + E I r_xx . r_xx) dx`` of all elements [J].

    The axial part follows :func:`axial_law` (with ``tension_only`` compressed points store nothing).
    """
    energy = 0.0
    gauss = weight.shape[0]
    for e in range(elements.shape[0]):
        i0 = elements[e, 0]
        i1 = elements[e, 1]
        i2 = elements[e, 2]
        i3 = elements[e, 3]
        for g in range(gauss):
            stretch2 = 0.0
            curvature2 = 0.0
            for k in range(3):
                rx = ds[g, 0] * q[i0, k] + ds[g, 1] * q[i1, k] + ds[g, 2] * q[i2, k] + ds[g, 3] * q[i3, k]
                stretch2 += rx * rx
                if bending_stiffness > 0.0:
                    rxx = dds[g, 0] * q[i0, k] + dds[g, 1] * q[i1, k] + dds[g, 2] * q[i2, k] + dds[g, 3] * q[i3, k]
                    curvature2 += rxx * rxx
            eps = 0.5 * (stretch2 - 1.0)
            energy += weight[g] * (
                axial_energy(eps, axial_rigidity, tension_only, width) + 0.5 * bending_stiffness * curvature2
            )
    return energy


@njit(cache=True)
def add_tangent(
    q, v, elements, weight, ds, axial_rigidity, strain_rate_coefficient, tension_only, width, stiffness_factor,
    damping_factor, active, slots, diag, off, in_matrix, margin, point,
):
    """Add ``stiffness_factor K + damping_factor C`` of the axial forces of all elements into a block matrix.

    ``K = dQ/de`` (material ``E A S_k' S_l' r_x r_x^T`` plus geometric ``sigma S_k' S_l' I``; the constant
    bending stiffness is added once, outside) and ``C = dQ/de'`` (``c_a S_k' S_l' r_x r_x^T``), at the points
    flagged ``active`` by :func:`internal_forces` (the generalised Jacobian of the tension-only law) and at
    the slack points within ``margin`` of the kink (strain above ``-margin``), which may turn taut during
    the next iterations: a matrix lacking a taut point's stiffness treats it explicitly, one holding the
    stiffness of a slack point is only stiffer than the Jacobian (slower, stable). Left
    out, so that the matrix stays symmetric and positive definite: the non-symmetric term
    ``c_a S_k' S_l' r_x r_x'^T`` (``|r_x'| c_a`` is ~1e-3 of ``E A`` per unit step) and the geometric term of
    compressed points. The residual is exact, so the converged step does not depend on these omissions.

    ``slots`` (E, 4, 4) holds where block (k, l) of element e lives: ``s >= 0`` is ``off[s]``, ``s < 0`` is
    ``diag[-s - 1]``, ``SKIP_SLOT`` marks the upper triangle (each pair is added once; see
    :mod:`sim.ancf.linalg`). Blocks are symmetric, so no transposition is needed. ``in_matrix`` (E, G) is
    set to the points included. ``point`` (G, 7) is scratch space.
    """
    gauss = weight.shape[0]
    # Per element: the symmetric 3 x 3 point matrices (xx, yy, zz, xy, xz, yz) and the geometric scalars,
    # weighted, then each element block as their sum with the shape-derivative products (one scattered write
    # per block instead of one per block and point). Every row of ``point`` is written before it is read.
    for e in range(elements.shape[0]):
        i0 = elements[e, 0]
        i1 = elements[e, 1]
        i2 = elements[e, 2]
        i3 = elements[e, 3]
        included = 0
        for g in range(gauss):
            d0 = ds[g, 0]
            d1 = ds[g, 1]
            d2 = ds[g, 2]
            d3 = ds[g, 3]
            rx0 = d0 * q[i0, 0] + d1 * q[i1, 0] + d2 * q[i2, 0] + d3 * q[i3, 0]
            rx1 = d0 * q[i0, 1] + d1 * q[i1, 1] + d2 * q[i2, 1] + d3 * q[i3, 1]
            rx2 = d0 * q[i0, 2] + d1 * q[i1, 2] + d2 * q[i2, 2] + d3 * q[i3, 2]
            eps = 0.5 * (rx0 * rx0 + rx1 * rx1 + rx2 * rx2 - 1.0)
            include = active[e, g] == 1 or (margin > 0.0 and eps > -margin)
            in_matrix[e, g] = 1 if include else 0
            if not include:
                for k in range(7):
                    point[g, k] = 0.0
                continue
            included += 1
            vx0 = d0 * v[i0, 0] + d1 * v[i1, 0] + d2 * v[i2, 0] + d3 * v[i3, 0]
            vx1 = d0 * v[i0, 1] + d1 * v[i1, 1] + d2 * v[i2, 1] + d3 * v[i3, 1]
            vx2 = d0 * v[i0, 2] + d1 * v[i1, 2] + d2 * v[i2, 2] + d3 * v[i3, 2]
            rate = rx0 * vx0 + rx1 * vx1 + rx2 * vx2
            sigma, _, stiffness, viscosity = axial_law(
                eps, rate, axial_rigidity, strain_rate_coefficient, tension_only, width
            )
            if active[e, g] == 0 or (stiffness == 0.0 and viscosity == 0.0):
                # Slack but kept within the margin, or held on the linear law: as if taut.
                stiffness = axial_rigidity
                viscosity = strain_rate_coefficient
            # Inside the rounded kink a fast-shortening point has d sigma / d eps < 0 (the damping gate
            # closes); the matrix keeps only the positive part, to stay positive definite.
            w = weight[g]
            material = w * max(stiffness_factor * stiffness + damping_factor * viscosity, 0.0)
            point[g, 0] = material * rx0 * rx0
            point[g, 1] = material * rx1 * rx1
            point[g, 2] = material * rx2 * rx2
            point[g, 3] = material * rx0 * rx1
            point[g, 4] = material * rx0 * rx2
            point[g, 5] = material * rx1 * rx2
            point[g, 6] = w * stiffness_factor * max(sigma, 0.0)
        if included == 0:
            continue
        for a in range(4):
            for b in range(4):
                slot = slots[e, a, b]
                if slot == SKIP_SLOT:
                    continue
                xx = yy = zz = xy = xz = yz = geometric = 0.0
                for g in range(gauss):
                    c = ds[g, a] * ds[g, b]
                    xx += c * point[g, 0]
                    yy += c * point[g, 1]
                    zz += c * point[g, 2]
                    xy += c * point[g, 3]
                    xz += c * point[g, 4]
                    yz += c * point[g, 5]
                    geometric += c * point[g, 6]
                # Indexed element by element: a slice expression would allocate in the inner loop.
                target = off[slot] if slot >= 0 else diag[-slot - 1]
                target[0, 0] += xx + geometric
                target[1, 1] += yy + geometric
                target[2, 2] += zz + geometric
                target[0, 1] += xy
                target[1, 0] += xy
                target[0, 2] += xz
                target[2, 0] += xz
                target[1, 2] += yz
                target[2, 1] += yz
