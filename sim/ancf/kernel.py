"""Compiled time integration of the ANCF net: generalised-alpha with Newton iterations.

Why implicit
------------
The cubic cable elements carry axial modes up to ``omega_max ~ 2e5 rad/s`` (0.5 m elements of Kevlar,
wave speed 9.5 km/s), ten times the mass-spring net's, and the Kelvin-Voigt strain-rate damping turns them
into real eigenvalues ``(c_a / E A) omega^2 ~ 1e6 1/s``. An explicit scheme would need steps below
~3e-6 s. The generalised-alpha method (Chung & Hulbert 1993, in the form of Arnold & Bruels 2007 for
``M q'' + Q(q, q') = F``) is unconditionally stable for linear systems, second-order accurate, and damps
the unresolved modes with a controlled spectral radius ``rho_inf`` at infinite frequency, while the
physical damping of the resolved modes is kept. Steps of 1e-4 s (the mass-spring engine's) are stable
with ``rho_inf = 0`` and give the same metrics; the engine caps the step at ``ancf.max_time_step``
(5e-5 s) because at 1e-4 s the energy balance of the whipping folded cables drifts by tens of percent.
With ``rho_inf >= 0.5`` steps of 1e-4 s are not stable on the folded net (the cables snap taut within a
step); ``rho_inf = 1`` (trapezoidal rule, energy-conserving) needs ~1e-5 s.

Step (``h`` the step, ``a`` the pseudo-acceleration, ``q''`` the true one)::

    (1 - alpha_m) a_{n+1} + alpha_m a_n = (1 - alpha_f) q''_{n+1} + alpha_f q''_n
    q_{n+1} = q_n + h q'_n + h^2 (1/2 - beta) a_n + h^2 beta a_{n+1}
    q'_{n+1} = q'_n + h (1 - gamma) a_n + h gamma a_{n+1}
    M q''_{n+1} + Q(q_{n+1}, q'_{n+1}) = F_ext(q_{n+1}, q'_{n+1}, t_{n+1})

with ``alpha_m = (2 rho - 1)/(rho + 1)``, ``alpha_f = rho/(rho + 1)``, ``gamma = 1/2 + alpha_f - alpha_m``,
``beta = (gamma + 1/2)^2 / 4``. Newton iterates on ``q''_{n+1}``; the iteration matrix is
``M + h gamma' C + h^2 beta' K`` (``gamma' = gamma (1 - alpha_f)/(1 - alpha_m)``, likewise ``beta'``), a
symmetric positive definite block matrix (tension-only keeps the geometric stiffness non-negative),
factored by :mod:`sim.ancf.linalg`.

Newton: the matrix carries the generalised Jacobian of the tension-only law at the iterate where it was
built (the stiffness of the points taut there). It is rebuilt whenever a point stiffer than ``E A / 2``
turns taut that the matrix lacks (a matrix without it would treat that point explicitly and diverge), when
an update is not at most ``POOR_CONTRACTION`` of the previous one, and at least every ``MAX_FACTOR_AGE``
steps; otherwise the factor is reused across iterations and steps (modified Newton). The iteration stops
when the update is below ``NEWTON_TOLERANCE``, or when the next one, predicted from the last two's
contraction, is (no confirming iteration). A point that went slack but is still in the matrix only makes
the matrix stiffer than the Jacobian (slower, stable).

The cables of the folded net sit exactly at the tension-only kink ``eps = 0`` (their halves are straight
at full length), where a point can cycle between taut and slack from one iteration to the next. Three
measures: the kink is rounded over ``KINK_WIDTH`` (the law is C1); a point that flips ``HOLD_AFTER_FLIPS``
times in one step is held on the linear law for the rest of the step (it sits at ``|eps| ~ 1e-7``, so the
compressive force this can allow is ``E A |eps| ~ 0.01 N``); optionally, an update that raises the
residual's norm is halved (up to ``MAX_HALVINGS`` times, a backtracking line search; off by default, it
did not pay on the default net). A step that has not converged after
``MAX_NEWTON_ITERATIONS`` is taken as it is and counted (:attr:`sim.ancf.engine.AncfStepper.statistics`).
The residual is always exact, so a converged step does not depend on the matrix. Momentum: the mass part
of the matrix is exact and internal forces are translation invariant, so every Newton update conserves the
total momentum to round-off.

The energy accumulators (dissipated by the material, work of the external forces) are integrated with the
trapezoidal rule over each step; the numerical dissipation of ``rho_inf < 1`` shows up in the driver's
energy balance, and is zero with ``rho_inf = 1`` (then the scheme is the trapezoidal rule).

External forces come from the shared kernel :mod:`sim.orbit.node_forces`; the chaser's state inside a
sample interval is interpolated as in the mass-spring engine.
"""

import numpy as np

from sim.ancf import linalg
from sim.ancf.element import add_tangent, internal_forces, strain_energy
from sim.jit import njit
from sim.orbit.interpolation import hermite_state
from sim.orbit.node_forces import environment
from sim.sample_rows import write_sample

# Layout of one sample row of scalar measurements (as in the mass-spring kernel).

# Layout of the carried integrator state ``carry``.
CARRY_DISSIPATED, CARRY_WORK = 0, 1  # accumulated energies since the shot [J]
CARRY_POWER_D, CARRY_POWER_W = 2, 3  # powers at the current time [W]
CARRY_FACTOR_AGE = 4  # steps since the Newton matrix was factored; < 0: no valid factor
CARRY_ITERATIONS, CARRY_FACTORISATIONS, CARRY_UNCONVERGED, CARRY_STEPS = 5, 6, 7, 8  # counters
CARRY_RESIDUAL_CHANGE = 9  # largest last Newton update of an unconverged step [m]
CARRY_REJECTED = 10  # steps rejected (Newton did not converge, or energy created) and retried as substeps
CARRY_BALANCE = 11  # energy balance E_kin + E_el + dissipated - work after the last accepted step [J]
CARRY_ENERGY_SCALE = 12  # initial energy (E_kin + E_el at the first step) [J]; 0: not measured yet
CARRY_LEVEL = 13  # sticky split level: every step is taken as at least 2^level substeps from now on [-]
CARRY_DRIFT_REFERENCE = 14  # energy balance when the sticky level was last raised (or at the start) [J]
CARRY_DRIFT_LIMIT = 15  # energy created, over the initial energy, that raises the sticky level [-] (drift_limit)
CARRY_SIZE = 16

ENERGY_STEP_GROWTH = 1e-3
"""Step control: a step whose energy balance grows by more than this fraction of the initial energy is
rejected like one whose Newton iteration failed [-]. The generalised-alpha scheme does not create energy
(rho_inf < 1 dissipates, rho_inf = 1 conserves it on linear systems); growth comes from cables snapping taut
within the step, which shorter steps resolve."""

MAX_SPLITS = 5
"""Step control: a step whose Newton iteration does not converge within ``MAX_NEWTON_ITERATIONS`` is rejected
and retried as 2, 4, ... ``2^MAX_SPLITS`` substeps from the state before it; at the last level the substeps
are taken as they are (counted unconverged) [-]. Without it a long step (``ancf.max_time_step`` up to 1e-3 s)
accepted unconverged iterates when the folded cables snapped taut and the run blew up a few steps later."""

DRIFT_PER_LEVEL = 0.05
"""Step control over the run: each time the energy balance has grown by this fraction of the initial energy
since the last raise (or the start), the split level becomes sticky one level finer (at most ``MAX_SPLITS``):
every later step is taken as twice as many substeps [-]. It catches a drift made of many steps each below
``ENERGY_STEP_GROWTH``: with rho_inf = 1 at 1e-4 s the 3 x 3 net created 51 % of its energy in 0.17 s, past
the driver's blow-up bound (``sim.driver.ENERGY_RUNAWAY``, 0.5, ten of these fractions); see
:func:`drift_limit`."""


DEFAULT_STEP_DRIFT_PER_LEVEL = 0.10
"""``DRIFT_PER_LEVEL`` at rho_inf = 0 and steps up to ``DEFAULT_STEP`` [-]: the default run (paper net,
7.8 % balance error at 5e-5 s) keeps its steps and cost; with 0.05 it took 1.4-1.7x longer for metrics
within 0.02 %. Longer steps at rho_inf = 0 need 0.05 (1e-3 s over 3 s ran away with 0.10 on the 5 x 5
net)."""

DEFAULT_STEP = 5e-5
"""The default ``ancf.max_time_step`` [s]."""


def drift_limit(spectral_radius: float, time_step: float) -> float:
    """The sticky level's trigger for a run at ``spectral_radius`` [-] and ``time_step`` [s]."""
    if spectral_radius == 0.0 and time_step <= DEFAULT_STEP * (1.0 + 1e-9):
        return DEFAULT_STEP_DRIFT_PER_LEVEL
    return DRIFT_PER_LEVEL


NEWTON_TOLERANCE = 1e-7
"""Convergence: largest change of a coordinate in the last Newton update, or in the next one as predicted
from the contraction of the last two (``|d_k|^2 / |d_(k-1)|``, when ``|d_k|`` is below
``PREDICTED_STOP_CONTRACTION |d_(k-1)|``: the skipped update is estimated to move no coordinate by more
than this) [m for positions, - for slopes].
1e-7 m over a 0.5 m element is a strain of 2e-7, a tension of 0.02 N in the default Kevlar cable: a fifth
of the offset the rounded kink already makes (``E A KINK_WIDTH / 2``). (1e-8 took an iteration more per
step and left more steps unconverged, for metrics equal to 1e-5.)"""

PREDICTED_STOP_CONTRACTION = 0.5
"""The predicted-update stop (``NEWTON_TOLERANCE``) is trusted only where the ratio of the last two updates
is below this [-]. Default deployment (issue 13, with the held points of
:func:`sim.ancf.element.internal_forces`): 7.95 -> 6.53 iterations and 6.05 -> 4.90 factorisations per step,
1.63 -> 1.41 ms of CPU per step, metrics within 0.07 % (docs/simulation.md); a bound of 1 (any contraction)
gave 6.49 and 4.90."""

MAX_NEWTON_ITERATIONS = 20
"""Iterations before a step is accepted as it is (and counted as unconverged) [-]."""

KINK_WIDTH = 2e-6
"""Strain over which the tension-only kink is rounded (:func:`sim.ancf.element.axial_law`) [-]: the law
stays C1, so Newton settles on points at the kink instead of cycling; it lowers a taut cable's tension by
``E A KINK_WIDTH / 2`` (0.1 N for the default Kevlar cable)."""

TANGENT_MARGIN = 0.0
"""Slack points with a strain above ``-TANGENT_MARGIN`` keep their stiffness in the Newton matrix [-]; 0: only
the points carrying force (the exact generalised Jacobian; a margin made the matrix too stiff and the
iteration slow)."""

HOLD_AFTER_FLIPS = 3
"""Tension-only: a quadrature point whose taut/slack state flips this many times within one step's Newton
iterations is held on the linear (taut) law for the rest of that step [-]."""

MAX_FACTOR_AGE = 20
"""Steps a Newton matrix may be reused while it keeps converging [-]."""

POOR_CONTRACTION = 0.8
"""Ratio of successive Newton updates above which the matrix is refactored [-]. A refactorisation costs
about two iterations, so a contraction of 0.5-0.8 is cheaper to iterate through (0.5 refactored 10 % more
often for the same iteration count; 0.9 left more steps unconverged)."""

MAX_HALVINGS = 0
"""Line search: halvings of a Newton update that raised the residual norm, before it is taken anyway
(0: no line search) [-]."""


def generalized_alpha(spectral_radius: float) -> np.ndarray:
    """(alpha_m, alpha_f, beta, gamma) for the spectral radius ``rho_inf`` in [0, 1] (Chung & Hulbert)."""
    rho = spectral_radius
    alpha_m = (2.0 * rho - 1.0) / (rho + 1.0)
    alpha_f = rho / (rho + 1.0)
    gamma = 0.5 + alpha_f - alpha_m
    beta = 0.25 * (gamma + 0.5) ** 2
    return np.array([alpha_m, alpha_f, beta, gamma])


@njit(cache=True)
def mass_product(indptr, indices, data, x, out):
    """``out = kron(M, I3) x`` for the scalar CSR mass matrix and vectors ``x`` (V, 3)."""
    for i in range(x.shape[0]):
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        for p in range(indptr[i], indptr[i + 1]):
            j = indices[p]
            m = data[p]
            s0 += m * x[j, 0]
            s1 += m * x[j, 1]
            s2 += m * x[j, 2]
        out[i, 0] = s0
        out[i, 1] = s1
        out[i, 2] = s2


@njit(cache=True)
def residual(q, v, accel, cr, cv, model, force, external, res):
    """``res = M q'' + Q(q, q') - F_ext`` at one state; returns (dissipated power [W], external power [W],
    largest tension [N], largest strain [-], taut points missing from the Newton matrix)."""
    (elements, weight, ds, dds, axial, damping, bending, tension_only, indptr, indices, data, lumped,
     ballistic, reflective, env, active, held, flip_count, in_matrix, environment_work) = model
    dissipated, tension, strain, flips = internal_forces(
        q, v, elements, weight, ds, dds, axial, damping, bending, tension_only, force, active, held, flip_count,
        HOLD_AFTER_FLIPS, in_matrix, KINK_WIDTH,
    )
    positions = lumped.shape[0]
    external[:, :] = 0.0
    power = environment(
        q[:positions], v[:positions], cr, cv, lumped, ballistic, reflective, env, external, environment_work
    )
    mass_product(indptr, indices, data, accel, res)
    for i in range(q.shape[0]):
        for k in range(3):
            res[i, k] += force[i, k]
    for i in range(positions):
        m = lumped[i]
        for k in range(3):
            res[i, k] -= m * external[i, k]
    return dissipated, power, tension, strain, flips


@njit(cache=True)
def initial_acceleration(q, v, cr, cv, model, matrix, accel, work):
    """Solve ``M q'' = F_ext - Q`` at the initial state with the factored mass matrix ``matrix``.

    Returns (dissipated power, external power) there."""
    base_diag, base_off, col_ptr, row_index, rank = matrix
    force, external, res, delta, scratch = work
    accel[:, :] = 0.0
    dissipated, power, _, _, _ = residual(q, v, accel, cr, cv, model, force, external, res)
    for i in range(res.shape[0]):
        for k in range(3):
            res[i, k] = -res[i, k]
    linalg.solve(base_diag, base_off, col_ptr, row_index, rank, res, accel, scratch)
    return dissipated, power


@njit(cache=True)
def step(q, v, accel, pseudo, carry, dt, cr, cv, model, newton, coefficients, work):
    """One generalised-alpha step in place. Returns (largest tension [N], largest strain [-]) at its end."""
    (elements, weight, ds, dds, axial, damping, bending, tension_only, indptr, indices, data, lumped,
     ballistic, reflective, env, active, held, flip_count, in_matrix, environment_work) = model
    (base_diag, base_off, diag, off, col_ptr, row_index, rank, update_ptr, update_a, update_b, update_target,
     slots, column, tangent_points) = newton
    force, external, res, delta, scratch, q_hat, v_hat, x = work
    alpha_m, alpha_f, beta, gamma = coefficients[0], coefficients[1], coefficients[2], coefficients[3]
    ratio = (1.0 - alpha_f) / (1.0 - alpha_m)
    dq = dt * dt * beta * ratio  # d q_{n+1} / d q''_{n+1}
    dv = dt * gamma * ratio  # d q'_{n+1} / d q''_{n+1}
    n = q.shape[0]
    for i in range(n):
        for k in range(3):
            known = (alpha_f * accel[i, k] - alpha_m * pseudo[i, k]) / (1.0 - alpha_m)
            q_hat[i, k] = q[i, k] + dt * v[i, k] + dt * dt * ((0.5 - beta) * pseudo[i, k] + beta * known)
            v_hat[i, k] = v[i, k] + dt * ((1.0 - gamma) * pseudo[i, k] + gamma * known)
            x[i, k] = accel[i, k]  # predictor: constant acceleration
    held[:, :] = 0
    flip_count[:, :] = 0
    q_new = q  # reuse the state arrays: q and v are rebuilt from q_hat, v_hat and x
    v_new = v
    tension = strain = dissipated = power = 0.0
    previous = 0.0
    change = 0.0
    accepted_norm = 0.0
    scale = 1.0
    halvings = 0
    converged = False
    for iteration in range(MAX_NEWTON_ITERATIONS):
        for i in range(n):
            for k in range(3):
                q_new[i, k] = q_hat[i, k] + dq * x[i, k]
                v_new[i, k] = v_hat[i, k] + dv * x[i, k]
        dissipated, power, tension, strain, flips = residual(q_new, v_new, x, cr, cv, model, force, external, res)
        carry[CARRY_ITERATIONS] += 1.0
        norm = 0.0
        for i in range(n):
            for k in range(3):
                norm += res[i, k] * res[i, k]
        if iteration > 0 and norm > accepted_norm and halvings < MAX_HALVINGS:
            # Line search: the full update raised the residual (the iterate crossed kinks of the tension-only
            # law); go back half way along it.
            scale *= 0.5
            halvings += 1
            for i in range(n):
                for k in range(3):
                    x[i, k] -= scale * delta[i, k]
            continue
        accepted_norm = norm
        halvings = 0
        scale = 1.0
        stale = carry[CARRY_FACTOR_AGE] < 0.0 or carry[CARRY_FACTOR_AGE] >= MAX_FACTOR_AGE or flips > 0
        if stale:
            _copy(base_diag, diag)
            _copy(base_off, off)
            add_tangent(
                q_new, v_new, elements, weight, ds, axial, damping, tension_only, KINK_WIDTH, dq, dv, active, slots,
                diag, off, in_matrix, TANGENT_MARGIN, tangent_points,
            )
            if not linalg.factor(diag, off, col_ptr, update_ptr, update_target, column):
                carry[CARRY_FACTOR_AGE] = -1.0
                q_new[0, 0] = np.nan
                return np.nan, np.nan
            carry[CARRY_FACTOR_AGE] = 0.0
            carry[CARRY_FACTORISATIONS] += 1.0
        for i in range(n):
            for k in range(3):
                res[i, k] = -res[i, k]
        linalg.solve(diag, off, col_ptr, row_index, rank, res, delta, scratch)
        largest = 0.0
        for i in range(n):
            for k in range(3):
                x[i, k] += delta[i, k]
                largest = max(largest, abs(delta[i, k]))
        change = dq * largest
        if not np.isfinite(change):
            q_new[0, 0] = np.nan
            return np.nan, np.nan
        # The update at this iteration is below the tolerance, or the next one is predicted to be: a modified
        # Newton iteration contracts linearly, ``change^2 / previous`` estimates the next update, and stopping
        # there saves the confirming iteration (and the factorisations its newly taut points force).
        if change < NEWTON_TOLERANCE or (
            iteration > 0 and change < PREDICTED_STOP_CONTRACTION * previous
            and change * change < NEWTON_TOLERANCE * previous
        ):
            converged = True
            break
        if iteration > 0 and change > POOR_CONTRACTION * previous:
            carry[CARRY_FACTOR_AGE] = -1.0  # refactor at the next iteration
        previous = change
    if not converged:
        carry[CARRY_UNCONVERGED] += 1.0
        carry[CARRY_RESIDUAL_CHANGE] = max(carry[CARRY_RESIDUAL_CHANGE], change)
    for i in range(n):
        for k in range(3):
            q_new[i, k] = q_hat[i, k] + dq * x[i, k]
            v_new[i, k] = v_hat[i, k] + dv * x[i, k]
            pseudo[i, k] = (alpha_f * accel[i, k] + (1.0 - alpha_f) * x[i, k] - alpha_m * pseudo[i, k]) / (
                1.0 - alpha_m
            )
            accel[i, k] = x[i, k]
    # Powers, tension and strain at the accepted state (the last residual was one update earlier).
    dissipated, power, tension, strain, _ = residual(q_new, v_new, x, cr, cv, model, force, external, res)
    half = 0.5 * dt
    carry[CARRY_DISSIPATED] += half * (carry[CARRY_POWER_D] + dissipated)
    carry[CARRY_WORK] += half * (carry[CARRY_POWER_W] + power)
    carry[CARRY_POWER_D] = dissipated
    carry[CARRY_POWER_W] = power
    if carry[CARRY_FACTOR_AGE] >= 0.0:
        carry[CARRY_FACTOR_AGE] += 1.0
    carry[CARRY_STEPS] += 1.0
    return tension, strain


@njit(cache=True)
def _copy(source, target):
    """``target[...] = source`` for C-contiguous arrays of one shape, as a loop over their elements: numba's slice
    assignment of one array to another allocates a copy where it cannot rule out their overlap, which the sample
    loop (compiled without numba's runtime) may not."""
    flat_source = source.reshape(-1)
    flat_target = target.reshape(-1)
    for i in range(flat_source.size):
        flat_target[i] = flat_source[i]


@njit(cache=True)
def controlled_step(
    q, v, accel, pseudo, carry, dt, r0, v0, r1, v1, sample_interval, tau, dtau, cr, cv, model, newton,
    coefficients, work, saved,
):
    """One step of ``dt`` from the fraction ``tau`` of the sample interval (``dtau`` per step), under the step
    control of ``MAX_SPLITS`` and ``DRIFT_PER_LEVEL``. Returns (largest tension [N], largest strain [-]) over
    the step.

    The Newton matrix's constant part (mass, bending at the full step) stays that of ``dt``: for a substep it is
    an approximation, which the exact residual makes a matter of iterations only."""
    saved_q, saved_v, saved_accel, saved_pseudo, saved_carry = saved
    momentum_work = work[0]
    if carry[CARRY_ENERGY_SCALE] <= 0.0:
        carry[CARRY_BALANCE] = _energy(q, v, model, momentum_work) + carry[CARRY_DISSIPATED] - carry[CARRY_WORK]
        carry[CARRY_ENERGY_SCALE] = max(carry[CARRY_BALANCE], 1e-300)
        carry[CARRY_DRIFT_REFERENCE] = carry[CARRY_BALANCE]
    growth = ENERGY_STEP_GROWTH * carry[CARRY_ENERGY_SCALE]
    _copy(q, saved_q)
    _copy(v, saved_v)
    _copy(accel, saved_accel)
    _copy(pseudo, saved_pseudo)
    for k in range(carry.size):
        saved_carry[k] = carry[k]
    tension = strain = 0.0
    start = int(carry[CARRY_LEVEL])
    level = start
    for level in range(start, MAX_SPLITS + 1):
        parts = 1 << level
        if level > start:
            _copy(saved_q, q)
            _copy(saved_v, v)
            _copy(saved_accel, accel)
            _copy(saved_pseudo, pseudo)
            for k in (CARRY_DISSIPATED, CARRY_WORK, CARRY_POWER_D, CARRY_POWER_W, CARRY_UNCONVERGED, CARRY_STEPS,
                      CARRY_BALANCE):
                carry[k] = saved_carry[k]
            carry[CARRY_REJECTED] += 1.0
            carry[CARRY_FACTOR_AGE] = -1.0  # the iteration matrix depends on the step
        tension = strain = 0.0
        failed = False
        for part in range(parts):
            hermite_state(r0, v0, r1, v1, sample_interval, tau + (part + 1) * dtau / parts, cr, cv)
            before = carry[CARRY_UNCONVERGED]
            t, e = step(q, v, accel, pseudo, carry, dt / parts, cr, cv, model, newton, coefficients, work)
            tension = max(tension, t)
            strain = max(strain, e)
            balance = _energy(q, v, model, momentum_work) + carry[CARRY_DISSIPATED] - carry[CARRY_WORK]
            created = balance - carry[CARRY_BALANCE] > growth
            carry[CARRY_BALANCE] = balance
            if (carry[CARRY_UNCONVERGED] > before or not np.isfinite(t) or created) and level < MAX_SPLITS:
                failed = True
                break
        if not failed:
            break
    if level > start:
        carry[CARRY_FACTOR_AGE] = -1.0
    if carry[CARRY_BALANCE] - carry[CARRY_DRIFT_REFERENCE] > carry[CARRY_DRIFT_LIMIT] * carry[CARRY_ENERGY_SCALE] and (
        start < MAX_SPLITS
    ):
        carry[CARRY_LEVEL] = start + 1
        carry[CARRY_DRIFT_REFERENCE] = carry[CARRY_BALANCE]
        carry[CARRY_FACTOR_AGE] = -1.0
    return tension, strain


@njit(cache=True)
def _kinetic_energy(v, indptr, indices, data, momentum_work):
    """``E_kin = 1/2 q'^T M q'`` [J] with the consistent mass matrix (CSR ``indptr, indices, data``);
    ``momentum_work`` (V, 3) receives ``M q'``."""
    mass_product(indptr, indices, data, v, momentum_work)
    kinetic = 0.0
    for i in range(v.shape[0]):
        kinetic += 0.5 * (v[i, 0] * momentum_work[i, 0] + v[i, 1] * momentum_work[i, 1] + v[i, 2] * momentum_work[i, 2])
    return kinetic


@njit(cache=True)
def _energy(q, v, model, momentum_work):
    """E_kin + E_el of the state [J] (as :func:`measure`, without the sample's other figures)."""
    (elements, weight, ds, dds, axial, damping, bending, tension_only, indptr, indices, data, lumped,
     ballistic, reflective, env, active, held, flip_count, in_matrix, environment_work) = model
    kinetic = _kinetic_energy(v, indptr, indices, data, momentum_work)
    return kinetic + strain_energy(q, elements, weight, ds, dds, axial, bending, tension_only, KINK_WIDTH)


@njit(cache=True)
def measure(q, v, model, translation_weight, bullets, bullet_pos, bullet_vel, com, com_vel, momentum_work):
    """Fill one sample: bullet states (4, 3), centre of mass and its velocity (3,); return (E_kin, E_el) [J].

    ``E_kin`` as :func:`_kinetic_energy`; the centre of mass is the first moment ``sum_v w_v q_v`` over the
    total mass (``w = M u``, ``u`` the rigid translation)."""
    (elements, weight, ds, dds, axial, damping, bending, tension_only, indptr, indices, data, lumped,
     ballistic, reflective, env, active, held, flip_count, in_matrix, environment_work) = model
    kinetic = _kinetic_energy(v, indptr, indices, data, momentum_work)
    total = 0.0
    for k in range(3):
        com[k] = 0.0
        com_vel[k] = 0.0
    for i in range(lumped.shape[0]):
        total += translation_weight[i]
    for i in range(q.shape[0]):
        w = translation_weight[i]
        for k in range(3):
            com[k] += w * q[i, k]
            com_vel[k] += w * v[i, k]
    for k in range(3):
        com[k] /= total
        com_vel[k] /= total
    for c in range(bullets.shape[0]):
        for k in range(3):
            bullet_pos[c, k] = q[bullets[c], k]
            bullet_vel[c, k] = v[bullets[c], k]
    elastic = strain_energy(q, elements, weight, ds, dds, axial, bending, tension_only, KINK_WIDTH)
    return kinetic, elastic


@njit(cache=True)
def sample_points(q, elements, knot_count, point_elements, point_shape, out):
    """Snapshot points (P, 3): the knots, then ``r(xi) = S(xi) e`` at the interior stations of the cables."""
    for i in range(knot_count):
        for k in range(3):
            out[i, k] = q[i, k]
    for p in range(point_elements.shape[0]):
        e = point_elements[p]
        for k in range(3):
            value = 0.0
            for a in range(4):
                value += point_shape[p, a] * q[elements[e, a], k]
            out[knot_count + p, k] = value


@njit(cache=True)
def advance(
    q, v, accel, pseudo, carry, ephemeris_r, ephemeris_v, sample_interval, steps_per_sample, model, newton,
    coefficients, translation_weight, bullets, knot_count, point_elements, point_shape,
    out_bullet_pos, out_bullet_vel, out_com, out_com_vel, out_scalars, out_points,
):
    """Advance ``len(ephemeris_r) - 1`` output samples in place (layout as the mass-spring kernel's
    ``advance``). Returns the number of samples completed with a finite state."""
    n = q.shape[0]
    work = (
        np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)),
        np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)),
    )
    cr = np.empty(3)
    cv = np.empty(3)
    saved = (np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty(CARRY_SIZE))
    return _advance_samples(
        q, v, accel, pseudo, carry, ephemeris_r, ephemeris_v, sample_interval, steps_per_sample, model, newton,
        coefficients, translation_weight, bullets, knot_count, point_elements, point_shape,
        out_bullet_pos, out_bullet_vel, out_com, out_com_vel, out_scalars, out_points, work, cr, cv, saved,
    )


@njit(cache=True, _nrt=False)
def _advance_samples(
    q, v, accel, pseudo, carry, ephemeris_r, ephemeris_v, sample_interval, steps_per_sample, model, newton,
    coefficients, translation_weight, bullets, knot_count, point_elements, point_shape,
    out_bullet_pos, out_bullet_vel, out_com, out_com_vel, out_scalars, out_points, work, cr, cv, saved,
):
    """:func:`advance`'s sample loop over the arrays it made, compiled without numba's reference counting (as
    the mass-spring kernel's ``_advance_samples``; nothing here or in its callees allocates or keeps an array,
    tests/test_kernel_compile.py).

    Hand-written for speed: measured in docs/simulation.md (ANCF engine, reference counting)."""
    dt = sample_interval / steps_per_sample
    dtau = 1.0 / steps_per_sample
    samples = ephemeris_r.shape[0] - 1
    for s in range(samples):
        r0 = ephemeris_r[s]
        v0 = ephemeris_v[s]
        r1 = ephemeris_r[s + 1]
        v1 = ephemeris_v[s + 1]
        largest_tension = 0.0
        largest_strain = 0.0
        for j in range(steps_per_sample):
            tension, strain = controlled_step(
                q, v, accel, pseudo, carry, dt, r0, v0, r1, v1, sample_interval, j * dtau, dtau, cr, cv, model,
                newton, coefficients, work, saved,
            )
            largest_tension = max(largest_tension, tension)
            largest_strain = max(largest_strain, strain)
        kinetic, elastic = measure(
            q, v, model, translation_weight, bullets, out_bullet_pos[s], out_bullet_vel[s], out_com[s],
            out_com_vel[s], work[0],
        )
        write_sample(
            out_scalars, s, kinetic, elastic, carry[CARRY_DISSIPATED], carry[CARRY_WORK], largest_tension,
            largest_strain,
        )
        sample_points(q, model[0], knot_count, point_elements, point_shape, out_points[s])
        if not np.isfinite(kinetic + elastic):
            return s
    return samples
