"""Net-target contact: the force law and the pass over the net's nodes and cable segments (compiled), and
the contact's explicit step limit.

**Normal force** (Hunt & Crossley 1975, with the damping of Lankarani & Nikravesh 1990 by default; the
family is reviewed by Gilardi & Sharf 2002): ``F_n = max(K delta^n (1 + D delta'), 0)`` for a penetration
``delta = r_c - f > 0``, ``f`` the signed distance of the contact point to the surface and ``r_c`` the
contact radius (half the cable diameter; ``contact.bullet_radius`` for bullets). ``D = 3 (1 - e^2) / (4 v0)``
(Lankarani-Nikravesh) or ``3 (1 - e) / (2 v0)`` (Hunt-Crossley), with ``v0`` the penetration rate when the
contact began (remembered per node and per segment at the start of each step; not below
``contact.min_impact_speed``, and not below the current ``|delta'|``, so that a contact struck again harder
is damped as that impact and the damping force stays within ``D v0`` of the elastic force). The force never
pulls.

**Friction**: regularised Coulomb, ``F_t = -mu F_n v_t / max(|v_t|, v_eps)``, ``v_t`` the tangential velocity
of the contact point relative to the body's surface point; viscous below ``v_eps`` (no stick state).

**What the explicit step can integrate**: the viscous coefficients (normal damping ``K delta^n D`` and the
friction's ``mu F_n / v_eps``) are capped at ``m / dt`` for the contact's mass ``m`` and the step ``dt``:
above it RK4 would amplify, not damp. ``m`` is a node's mass shared among the contacts it can take part in
(its cables, and its own contact if it has one): ``m_i / k_i``; for a segment ``1 / ((1-t)^2/m_a + t^2/m_b)``
of those shares, so that a knot pressed through its four cables is not damped four times over. The cap
raises the friction's regularisation speed to ``mu F_n dt / m`` on a light node pressed hard (a knot with
1000 N at dt = 2e-5 s: 9 m/s), i.e. slip that one step cannot stop is not stopped within that step.

**Where**: every node (knots, interior points with the cable's radius and ``K``; bullets as spheres of
``contact.bullet_radius`` with ``contact.bullet_stiffness``), and every cable segment where it bulges into the
body beyond its ends: a segment a-b takes the penetration in excess of the chord of its ends' own,
``delta_s = max_t [r_c - f(a + t (b - a))] - ((1 - t) delta_a + t delta_b)`` (``delta_a, delta_b`` clipped at
0; the maximum over t of a concave function: in closed form on a sphere and a cylinder's side, else found by
bracketing), so that a target smaller than a mesh
cannot pass between knots, a cable lying on a face adds nothing to its knots' contacts, and a contact moving
from the middle of a segment to its end fades out instead of jumping. Its force ``F`` acts at the segment's
point ``s`` (shared ``(1 - t)`` to a and ``t`` to b) and, as the gradient of ``-(1-t) delta_a - t delta_b``,
``-F_n (1 - t) n_a`` at a and ``-F_n t n_b`` at b: the excess is what the bulge adds to the ends' support.
Every penetration is a continuous function of the node positions: contacts switch on and off without jumps
in force or stored energy.

**Balance**: the body receives ``-F`` at the contact point of the net (node position, or ``s``); with the
moment taken about its centre from that point, the net + target total linear and angular momentum are
unchanged by contact (exactly per force evaluation).

**Energy**: the elastic part stores ``U = K delta^(n+1) / (n+1)``; the damping and friction power is
returned as dissipated, so the energy balance of the run stays closed.
"""

import math

import numpy as np

from sim.capture.geometry import SHAPE_CYLINDER, point_distance, segment_excess, segment_to_axis, segment_to_point
from sim.capture.rigid_body import BODY_OMEGA, BODY_POS, BODY_QUAT, BODY_VEL, rotate, rotate_back, rotation
from sim.jit import njit

# Layout of the target's parameter vector ``params``.
P_ACTIVE, P_SHAPE = 0, 1
P_DIMS = 2  # 2, 3, 4: shape parameters (see sim.capture.geometry) [m]
P_MASS = 5  # [kg]
P_INERTIA = 6  # 6, 7, 8: principal moments [kg m^2]
P_BALLISTIC, P_REFLECTIVE = 9, 10  # Cd A / m, Cr A / m [m^2/kg]
P_STIFFNESS, P_EXPONENT = 11, 12  # K [N/m^n], n [-]
P_DAMPING = 13  # D v0 [-]: 3 (1 - e^2) / 4 or 3 (1 - e) / 2
P_MIN_SPEED = 14  # [m/s]
P_FRICTION, P_FRICTION_SPEED = 15, 16  # mu [-], v_eps [m/s]
P_CABLE_RADIUS = 17  # contact radius of cable segments [m]
P_BOUND = 18  # bounding radius of the body [m]
P_STEP = 19  # the integration step in use [s] (set by the step loop)
P_OMEGA_DT = 20  # largest omega dt of a contact (CONTACT_OMEGA_DT) [-]
P_REFINE = 21  # steps per base step near the body in output intervals beyond CONTACT_HORIZON [-]
P_BODY_INVERSE_MASS = 22  # 1 / the body's mass along a contact's normal (Target.contact_mass) [1/kg]
P_SIZE = 23


@njit(cache=True, error_model="numpy")
def depth_power(depth, exponent):
    """``depth ** exponent`` [m^n] of a penetration ``depth`` [m]; for Hertz's 3/2 (``contact.exponent``'s default)
    as ``depth * sqrt(depth)``, within 2 ulp of the power (tested). Kept for speed: ``delta^n`` and
    ``delta^(n+1)`` by two ``pow`` calls took 27.7 ns, by one square root 2.8 ns (a compiled loop of 200,000); the
    contact law did two or three per contact and force evaluation, now this one (the energy is ``K delta^n`` times
    ``delta / (n+1)``): the baseline's 4.5 m runs 0.959x (sphere) and 0.950x (tumbling cylinder) CPU per step, 5
    alternating rounds."""
    if exponent == 1.5:
        return depth * math.sqrt(depth)
    return depth**exponent


@njit(cache=True, error_model="numpy")
def _law(params, stiffness, depth, depth_rate, nx, ny, nz, ux, uy, uz, memory, update, mass):
    """The force law of one contact of penetration ``depth`` [m] growing at ``depth_rate`` [m/s], outward
    normal n, velocity u of the net's contact point relative to the body's material point there [m/s],
    impact-speed ``memory`` [m/s] and contact mass ``mass`` [kg].

    Returns (normal force [N], friction force (3) [N], dissipated power [W], stored energy [J], memory).
    """
    v0 = memory if memory > 0.0 else max(depth_rate, params[P_MIN_SPEED])
    if update and memory <= 0.0:
        memory = v0
    exponent = params[P_EXPONENT]
    # A contact hit again faster than it began is damped as that faster impact: |D delta'| stays below D v0,
    # so the damping force never exceeds (D v0) times the elastic one.
    v0 = max(v0, abs(depth_rate))
    # Viscous coefficients the explicit step can integrate: c dt / m <= 1 for the contact's mass.
    reach = mass / params[P_STEP]
    elastic = stiffness * depth_power(depth, exponent)
    damping = min(params[P_DAMPING] / v0, reach / max(elastic, 1e-300))
    # Hunt and Crossley's normal force, max(K delta^n (1 + D delta'), 0).
    fn = max(elastic * (1.0 + damping * depth_rate), 0.0)
    # Tangential slip about the unit normal (n may be shorter than 1 at an edge, see contact_forces).
    inv = 1.0 / max(math.sqrt(nx * nx + ny * ny + nz * nz), 1e-300)
    normal_speed = (ux * nx + uy * ny + uz * nz) * inv
    tx = ux - normal_speed * nx * inv
    ty = uy - normal_speed * ny * inv
    tz = uz - normal_speed * nz * inv
    slip = math.sqrt(tx * tx + ty * ty + tz * tz)
    ft = -params[P_FRICTION] * fn / max(slip, params[P_FRICTION_SPEED], params[P_FRICTION] * fn / reach)
    dissipated = (fn - elastic) * depth_rate - ft * slip * slip
    energy = elastic * depth / (exponent + 1.0)  # K delta^(n+1) / (n+1)
    return fn, ft * tx, ft * ty, ft * tz, dissipated, energy, memory


@njit(cache=True, error_model="numpy")
def reduced_mass(mass, inverse_body_mass):
    """The mass [kg] of a contact between a point of ``mass`` [kg] and the body: ``1 / (1 / m + 1 / M_n)``,
    ``inverse_body_mass`` [1/kg] the inverse of the body's mass along the contact's normal
    (:meth:`sim.capture.target.Target.contact_mass`; ``params[P_BODY_INVERSE_MASS]`` in the kernels). A light
    body moves with the point it is hit by: the contact is stiffer for the pair than for the point against a
    fixed body, which the step and the viscous and friction caps must resolve."""
    return 1.0 / (1.0 / mass + inverse_body_mass)


@njit(cache=True, error_model="numpy")
def _relative_velocity(body, wwx, wwy, wwz, rx, ry, rz, vx, vy, vz):
    """Velocity of a net point at lever arm r from the body's centre relative to the body's material point."""
    return (
        vx - (body[BODY_VEL] + wwy * rz - wwz * ry),
        vy - (body[BODY_VEL + 1] + wwz * rx - wwx * rz),
        vz - (body[BODY_VEL + 2] + wwx * ry - wwy * rx),
    )


@njit(cache=True, error_model="numpy")
def _contact(params, stiffness, body, turn, wwx, wwy, wwz, px, py, pz, vx, vy, vz, radius, memory, update, mass):
    """One contact of a point of the net at ECI-relative position p with velocity v against the body (its
    attitude's ``rotation``, ``turn``).

    Returns (touching, force on the net point (3), lever arm p - centre (3), dissipated power [W], stored
    energy [J], normal force [N], new memory).
    """
    rx = px - body[BODY_POS]
    ry = py - body[BODY_POS + 1]
    rz = pz - body[BODY_POS + 2]
    bx, by, bz = rotate_back(turn, rx, ry, rz)
    f, nbx, nby, nbz = point_distance(int(params[P_SHAPE]), params[P_DIMS:P_DIMS + 3], bx, by, bz)
    depth = radius - f
    if depth <= 0.0:
        return False, 0.0, 0.0, 0.0, rx, ry, rz, 0.0, 0.0, 0.0, 0.0
    nx, ny, nz = rotate(turn, nbx, nby, nbz)
    ux, uy, uz = _relative_velocity(body, wwx, wwy, wwz, rx, ry, rz, vx, vy, vz)
    fn, ftx, fty, ftz, dissipated, energy, memory = _law(
        params, stiffness, depth, -(ux * nx + uy * ny + uz * nz), nx, ny, nz, ux, uy, uz, memory, update, mass
    )
    return True, fn * nx + ftx, fn * ny + fty, fn * nz + ftz, rx, ry, rz, dissipated, energy, fn, memory


@njit(cache=True, error_model="numpy")
def _forget(update, memory, energy, index):
    """A node or segment out of contact: at a step's start (``update``) its impact memory and its stored
    contact energy go back to 0."""
    if update:
        memory[index] = 0.0
        energy[index] = 0.0


@njit(cache=True, error_model="numpy")
def contact_forces(pos, vel, contact_mass, springs, node_radius, node_stiffness, params, body, node_memory,
                   spring_memory, update, force, body_force, body_torque, outcode, node_energy, spring_energy,
                   scan, candidates, spring_candidates, candidate_count, near, near_springs, near_count, origin,
                   near_skin):
    """Add the contact forces on the net's nodes to ``force`` (n, 3) [N]; write the reaction on the body
    (``body_force`` [N], ``body_torque`` about its centre [N m], ECI axes).

    Contacts: every cable segment (``springs``) at its point closest to the surface, with the cable's radius
    and ``params[P_STIFFNESS]``; and the nodes with ``node_stiffness > 0`` (the bullets; isolated points) with
    their own radius and stiffness. ``update``: the state is the start of a step: remember the impact speed
    of new contacts and forget ended ones. Returns (dissipated power [W], stored contact energy [J], total
    normal force [N], number of contacts). ``outcode`` (n,) int: work array (``_outcode``). With ``update``,
    each node's and segment's stored elastic energy [J] goes to ``node_energy`` (n,) and ``spring_energy``
    (springs,) (0 out of contact): the contact step of the next output interval starts from it.

    ``scan`` (a step's first evaluation): every node and segment is tested, and those within
    ``CANDIDATE_MARGIN`` plus twice the step's travel at the fastest node's speed of the body's reach are
    listed (``candidates`` (n,), ``spring_candidates`` (springs,) int, their numbers in ``candidate_count``
    (2,)); the step's later evaluations test only those: the others cannot reach the body within the step.
    The contacts found, and their order, are the same either way.

    The near list (``near`` (n,), ``near_springs`` (springs,), their numbers in ``near_count`` (2,)): a scan
    tests only the nodes and segments listed as within ``near_skin[0]`` [m] of
    the body's reach when the list was made (node positions and the body's centre then in ``origin``
    (n + 1, 3)), as long as no node has moved, plus the body's centre, by more than that skin less this
    step's candidate margin since: every point not listed is then beyond the margin, where the full scan
    would neither list it nor find it touching (its memory was forgotten when the list was made). Otherwise
    the scan tests everything and, at a step's start (``update``), makes the list anew with ``NEAR_SKIN``
    beyond the margin (``near_skin[0] < 0``: no list yet). The contacts, their order and every bit of the
    result are the full scan's.
    """
    # The attitude's matrix once for the pass: every node and segment near the body is turned by it.
    turn = rotation(body[BODY_QUAT:BODY_QUAT + 4])
    cx, cy, cz = body[BODY_POS], body[BODY_POS + 1], body[BODY_POS + 2]
    wwx, wwy, wwz = rotate(turn, body[BODY_OMEGA], body[BODY_OMEGA + 1], body[BODY_OMEGA + 2])
    bound = params[P_BOUND]
    inverse_body = params[P_BODY_INVERSE_MASS]
    for k in range(3):
        body_force[k] = 0.0
        body_torque[k] = 0.0
    dissipated = 0.0
    energy = 0.0
    total = 0.0
    count = 0
    radius = params[P_CABLE_RADIUS]
    n = pos.shape[0]
    margin = 0.0
    full = False  # test every node and segment (else the near list, or the step's candidates)
    keep = False  # and make the near list anew
    skin = 0.0
    if scan:
        fastest, moved = _motion(pos, vel, body[BODY_VEL], body[BODY_VEL + 1], body[BODY_VEL + 2], origin)
        spin = math.sqrt(wwx * wwx + wwy * wwy + wwz * wwz) * bound
        margin = CANDIDATE_MARGIN + 2.0 * params[P_STEP] * (math.sqrt(fastest) + spin)
        drift = math.sqrt(moved) + math.sqrt((cx - origin[n, 0]) ** 2 + (cy - origin[n, 1]) ** 2
                                             + (cz - origin[n, 2]) ** 2)
        full = near_skin[0] < 0.0 or drift + margin + PREFILTER_MARGIN > near_skin[0]
        # Only a step's start makes the list: it forgets the contacts of whatever it leaves out.
        keep = full and update
        skin = margin + NEAR_SKIN if keep else margin
    slab = bound + radius + skin + PREFILTER_MARGIN
    listed = 0
    near_listed = 0
    for j in range(n if full else (near_count[0] if scan else candidate_count[0])):
        i = j if full else (near[j] if scan else candidates[j])
        dx = pos[i, 0] - cx
        dy = pos[i, 1] - cy
        dz = pos[i, 2] - cz
        if full:
            outcode[i] = _outcode(dx, dy, dz, slab)
        stiffness = node_stiffness[i]
        if stiffness <= 0.0:
            continue
        reach = bound + node_radius[i]
        gap2 = dx * dx + dy * dy + dz * dz
        if scan and gap2 < (reach + margin) ** 2:
            candidates[listed] = i
            listed += 1
        if keep and gap2 < (reach + skin) ** 2:
            near[near_listed] = i
            near_listed += 1
        if gap2 >= reach * reach:
            _forget(update, node_memory, node_energy, i)
            continue
        touching, fx, fy, fz, rx, ry, rz, d, e, fn, memory = _contact(
            params, stiffness, body, turn, wwx, wwy, wwz, pos[i, 0], pos[i, 1], pos[i, 2], vel[i, 0], vel[i, 1],
            vel[i, 2], node_radius[i], node_memory[i], update, reduced_mass(contact_mass[i], inverse_body),
        )
        if update:
            node_memory[i] = memory if touching else 0.0
            node_energy[i] = e if touching else 0.0
        if not touching:
            continue
        force[i, 0] += fx
        force[i, 1] += fy
        force[i, 2] += fz
        _react(body_force, body_torque, fx, fy, fz, rx, ry, rz)
        dissipated += d
        energy += e
        total += fn
        count += 1
    if scan:
        candidate_count[0] = listed
    if keep:
        near_count[0] = near_listed
    stiffness = params[P_STIFFNESS]
    reach = bound + radius
    shape = int(params[P_SHAPE])
    dims = params[P_DIMS:P_DIMS + 3]
    listed = 0
    near_listed = 0
    for j in range(springs.shape[0] if full else (near_count[1] if scan else candidate_count[1])):
        s = j if full else (near_springs[j] if scan else spring_candidates[j])
        a = springs[s, 0]
        b = springs[s, 1]
        # Both ends beyond one face of the box around the bounding sphere (with the margin, or the skin): the
        # cheapest rejection (most of the net); then the distance of the body's centre to the segment.
        if full and outcode[a] & outcode[b] != 0:
            gap2 = math.inf
        else:
            gap2 = segment_to_point(pos, a, b, cx, cy, cz)
            if scan and gap2 < (reach + margin) ** 2:
                spring_candidates[listed] = s
                listed += 1
            if keep and gap2 < (reach + skin) ** 2:
                near_springs[near_listed] = s
                near_listed += 1
        if gap2 >= reach * reach:
            _forget(update, spring_memory, spring_energy, s)
            continue
        ex = pos[b, 0] - pos[a, 0]
        ey = pos[b, 1] - pos[a, 1]
        ez = pos[b, 2] - pos[a, 2]
        ax = pos[a, 0] - cx
        ay = pos[a, 1] - cy
        az = pos[a, 2] - cz
        pax, pay, paz = rotate_back(turn, ax, ay, az)
        sbx, sby, sbz = rotate_back(turn, ex, ey, ez)
        # A cylinder lies in the capsule of its radius around its axis: a segment farther from the axis than
        # that radius plus the cable's cannot touch it (tighter than the bounding sphere along the sides).
        if shape == SHAPE_CYLINDER and segment_to_axis(dims[1], pax, pay, paz, sbx, sby, sbz) >= (
            dims[0] + radius + PREFILTER_MARGIN
        ) ** 2:
            _forget(update, spring_memory, spring_energy, s)
            continue
        fa, nax, nay, naz = point_distance(shape, dims, pax, pay, paz)
        fb, nbx, nby, nbz = point_distance(shape, dims, pax + sbx, pay + sby, paz + sbz)
        da = max(radius - fa, 0.0)
        db = max(radius - fb, 0.0)
        slope = db - da
        t, lo, hi = segment_excess(shape, dims, pax, pay, paz, sbx, sby, sbz, fa, nax, nay, naz, fb, nbx, nby, nbz,
                                   slope, radius - da)
        if t < 0.0:
            _forget(update, spring_memory, spring_energy, s)
            continue
        fs, nsx, nsy, nsz = point_distance(shape, dims, pax + t * sbx, pay + t * sby, paz + t * sbz)
        depth = radius - fs - ((1.0 - t) * da + t * db)
        if depth <= 0.0:
            _forget(update, spring_memory, spring_energy, s)
            continue
        # The gradient of the penetration (Danskin): the normals on both sides of the minimum, combined so
        # that the derivative along the segment vanishes. Smooth surfaces: both are n(t) (and the minimum found
        # in closed form has no bracket, lo = hi); an edge: a blend, shorter than 1, without which a cable
        # pressed over an edge would not conserve energy.
        if hi > lo:
            _, lx, ly, lz = point_distance(shape, dims, pax + lo * sbx, pay + lo * sby, paz + lo * sbz)
            _, hx, hy, hz = point_distance(shape, dims, pax + hi * sbx, pay + hi * sby, paz + hi * sbz)
            g_lo = lx * sbx + ly * sby + lz * sbz + slope
            g_hi = hx * sbx + hy * sby + hz * sbz + slope
            alpha = g_hi / (g_hi - g_lo) if g_hi - g_lo > 0.0 else 0.5
            nsx = alpha * lx + (1.0 - alpha) * hx
            nsy = alpha * ly + (1.0 - alpha) * hy
            nsz = alpha * lz + (1.0 - alpha) * hz
        # The segment's point s, and its end nodes, in ECI axes with velocities relative to the body.
        nx, ny, nz = rotate(turn, nsx, nsy, nsz)
        rx = ax + t * ex
        ry = ay + t * ey
        rz = az + t * ez
        wa = 1.0 - t
        ux, uy, uz = _relative_velocity(
            body, wwx, wwy, wwz, rx, ry, rz, wa * vel[a, 0] + t * vel[b, 0], wa * vel[a, 1] + t * vel[b, 1],
            wa * vel[a, 2] + t * vel[b, 2],
        )
        rate = -(ux * nx + uy * ny + uz * nz)
        # The chord's share: the ends' own penetration is not this contact's (the rate of the excess).
        n1x = n1y = n1z = n2x = n2y = n2z = 0.0
        if da > 0.0:
            n1x, n1y, n1z = rotate(turn, nax, nay, naz)
            u1x, u1y, u1z = _relative_velocity(body, wwx, wwy, wwz, ax, ay, az, vel[a, 0], vel[a, 1], vel[a, 2])
            rate += wa * (u1x * n1x + u1y * n1y + u1z * n1z)
        if db > 0.0:
            n2x, n2y, n2z = rotate(turn, nbx, nby, nbz)
            u2x, u2y, u2z = _relative_velocity(
                body, wwx, wwy, wwz, ax + ex, ay + ey, az + ez, vel[b, 0], vel[b, 1], vel[b, 2]
            )
            rate += t * (u2x * n2x + u2y * n2y + u2z * n2z)
        fn, ftx, fty, ftz, d, e, memory = _law(
            params, stiffness, depth, rate, nx, ny, nz, ux, uy, uz, spring_memory[s], update,
            1.0 / (wa * wa / contact_mass[a] + t * t / contact_mass[b] + inverse_body),
        )
        if update:
            spring_memory[s] = memory
            spring_energy[s] = e
        fx = fn * nx + ftx
        fy = fn * ny + fty
        fz = fn * nz + ftz
        force[a, 0] += wa * (fx - fn * n1x)
        force[a, 1] += wa * (fy - fn * n1y)
        force[a, 2] += wa * (fz - fn * n1z)
        force[b, 0] += t * (fx - fn * n2x)
        force[b, 1] += t * (fy - fn * n2y)
        force[b, 2] += t * (fz - fn * n2z)
        _react(body_force, body_torque, fx, fy, fz, rx, ry, rz)
        _react(body_force, body_torque, -wa * fn * n1x, -wa * fn * n1y, -wa * fn * n1z, ax, ay, az)
        _react(body_force, body_torque, -t * fn * n2x, -t * fn * n2y, -t * fn * n2z, ax + ex, ay + ey, az + ez)
        dissipated += d
        energy += e
        total += fn
        count += 1
    if scan:
        candidate_count[1] = listed
    if keep:
        near_count[1] = near_listed
        for i in range(n):
            for k in range(3):
                origin[i, k] = pos[i, k]
        origin[n, 0] = cx
        origin[n, 1] = cy
        origin[n, 2] = cz
        near_skin[0] = skin
    return dissipated, energy, total, count


CANDIDATE_MARGIN = 0.01
"""Distance beyond the body's reach, in addition to twice a step's travel, within which a step's first force
evaluation lists a node or segment for the step's later ones [m]: a point moves far less within a step."""

NEAR_SKIN = 0.03
"""Distance beyond a step's candidate margin within which the contact pass lists the nodes and segments near
the body for the steps that follow (the near list of ``contact_forces``) [m]. Larger: a longer list tested
at every step; smaller: the full scan more often."""

PREFILTER_MARGIN = 1e-12
"""Added to the reach of the cheap rejections [m]: a point they reject is farther than the exact tests' reach by
far more than round-off, so that they never reject what the exact tests would keep."""


@njit(cache=True, error_model="numpy", fastmath={"nnan", "ninf", "nsz"})
def _motion(pos, vel, ux, uy, uz, origin):
    """(the largest squared speed of a node relative to (ux, uy, uz) [m^2/s^2], the largest squared distance
    of a node from its row of ``origin`` [m^2]). Maxima of squares are the same in any order, so the flags
    (which allow no reassociation or contraction of the sums) leave every bit as it is while letting LLVM take
    the maxima several nodes at a time; their effect alone was not measured (the near list's figures include
    it, docs/simulation.md)."""
    fastest = 0.0
    moved = 0.0
    for i in range(pos.shape[0]):
        fastest = max(fastest, (vel[i, 0] - ux) ** 2 + (vel[i, 1] - uy) ** 2 + (vel[i, 2] - uz) ** 2)
        moved = max(moved, (pos[i, 0] - origin[i, 0]) ** 2 + (pos[i, 1] - origin[i, 1]) ** 2
                    + (pos[i, 2] - origin[i, 2]) ** 2)
    return fastest, moved


@njit(cache=True)
def _outcode(dx, dy, dz, slab):
    """Bits of the faces of the cube of half-side ``slab`` [m] that offset (dx, dy, dz) lies beyond (Cohen-
    Sutherland): a segment whose ends share a bit lies wholly outside the cube, so farther than ``slab``."""
    code = 0
    if dx > slab:
        code |= 1
    elif dx < -slab:
        code |= 2
    if dy > slab:
        code |= 4
    elif dy < -slab:
        code |= 8
    if dz > slab:
        code |= 16
    elif dz < -slab:
        code |= 32
    return code


@njit(cache=True, error_model="numpy")
def _react(body_force, body_torque, fx, fy, fz, rx, ry, rz):
    """The body's share of a contact: ``-F`` applied at lever arm r from its centre."""
    body_force[0] -= fx
    body_force[1] -= fy
    body_force[2] -= fz
    body_torque[0] -= ry * fz - rz * fy
    body_torque[1] -= rz * fx - rx * fz
    body_torque[2] -= rx * fy - ry * fx


def damping_constant(law: str, restitution: float) -> float:
    """``D v0`` [-] of the damping law: Lankarani-Nikravesh ``3 (1 - e^2) / 4``, Hunt-Crossley ``3 (1 - e) / 2``,
    Flores et al. (2011) ``8 (1 - e) / (5 e)`` (e not below 1e-3)."""
    if law == "hunt_crossley":
        return 1.5 * (1.0 - restitution)
    if law == "flores":
        return 1.6 * (1.0 - restitution) / max(restitution, 1e-3)
    return 0.75 * (1.0 - restitution**2)


@njit(cache=True, error_model="numpy")
def contact_stiffness(stiffness, exponent, energy):
    """Linearised stiffness [N/m] ``dF/d delta = n K delta^(n-1)`` of a contact at the deepest penetration
    ``energy`` [J] (stored elastic energy plus the kinetic energy of the approach) can reach:
    ``K delta^(n+1) / (n+1) = energy`` (an undamped impact on a fixed body; damping only shortens it)."""
    depth = ((exponent + 1.0) * energy / stiffness) ** (1.0 / (exponent + 1.0))
    return exponent * stiffness * depth ** (exponent - 1.0)


@njit(cache=True, error_model="numpy")
def contact_frequency(stiffness, exponent, mass, energy):
    """Linearised angular frequency [rad/s] ``sqrt(n K delta^(n-1) / m)`` of a contact of ``mass`` [kg] at the
    deepest penetration ``energy`` [J] can reach (:func:`contact_stiffness`)."""
    return math.sqrt(contact_stiffness(stiffness, exponent, energy) / mass)


CONTACT_OMEGA_DT = 1.0
"""Largest ``omega dt`` of the stiffest contact in the steps where the net is near the body [-]: RK4 is stable
to 2.83, but an impact lasting ~pi / omega must take several steps for its restitution and energy to be
right (at 1.0 the default net's energy balance closes to ~1e-3 through a capture)."""

CONTACT_HORIZON = 1e-3
"""Longest output interval [s] whose step is set from its own contacts (``sim.capture.coupling.
steps_in_interval``): the estimate starts from the speeds at the interval's start, and a knot is whipped from
a few to 50 m/s within a few milliseconds. Longer intervals near the body take ``contact_step_limit``."""

WHIP_FACTOR = 5.0
"""Impact speed of the net's light inner knots over the shooting speed [-]: they are whipped ahead of the
bullets at the peak (about 50 m/s for a 10 m/s shot of the default net)."""


def contact_step_limit(scenario) -> float:
    """The integration step [s] near the target, ``inf`` without a target.

    A contact is a spring of stiffness ``dF/d delta = n K delta^(n-1)``; at the deepest penetration of a
    node hitting at ``v`` its frequency is ``omega = sqrt(n K delta^(n-1) / m)`` (``omega ~ v^0.2`` for
    n = 3/2). The step keeps ``omega dt <= CONTACT_OMEGA_DT`` for the cable's mass per segment contact
    ``m_c / (2 n)`` (see the module's docstring) with ``K``, and the bullets with their mass and
    ``contact.bullet_stiffness``, each paired with the body's mass along the normal (:func:`reduced_mass`),
    at ``v = WHIP_FACTOR`` times the approach speed (the bullets' speed plus
    the target's speed and its surface speed from spin). This is the a-priori step of the hardest impact;
    the engine sets its step in each output interval from the contacts the net can make in it
    (``sim.capture.coupling.steps_in_interval``: each point's own speed and contact energy, and the frequency
    bound of all the contacts near at once), and keeps the deployment's step in the flight before contact.
    """
    return min(contact_step_limits(scenario).values(), default=math.inf)


def contact_step_limits(scenario) -> dict[str, float]:
    """The step [s] each contact stiffness allows (:func:`contact_step_limit`), by the field that sets it:
    ``contact.stiffness`` (the cable's contacts) and ``contact.bullet_stiffness``; empty without a target."""
    target = getattr(scenario, "target", None)
    if target is None:
        return {}
    contact = scenario.contact
    net = scenario.net
    per_contact = 0.5 * net.cable_mass / net.segments_per_cable
    spin = math.sqrt(sum(w * w for w in target.angular_velocity)) * target.bounding_radius()
    speed = WHIP_FACTOR * (scenario.bullets.speed + math.sqrt(sum(v * v for v in target.velocity)) + spin)
    limits = {}
    inverse_body_mass = 1.0 / target.contact_mass()
    for field, point, stiffness in (("contact.stiffness", per_contact, contact.stiffness),
                                    ("contact.bullet_stiffness", scenario.bullets.mass, contact.bullet_stiffness)):
        mass = reduced_mass(point, inverse_body_mass)
        omega = contact_frequency(stiffness, contact.exponent, mass, 0.5 * mass * speed * speed)
        limits[field] = CONTACT_OMEGA_DT / omega
    return limits


def contact_refinement(scenario, time_step: float) -> int:
    """Steps per deployment step of ``time_step`` [s] in the intervals near the target [-] (1 without one)."""
    return max(1, math.ceil(time_step / contact_step_limit(scenario) - 1e-9))


def node_contacts(model, cable_radius: float, contact) -> tuple[np.ndarray, np.ndarray]:
    """(n,) contact radius [m] and stiffness [N/m^n] of each node's own contact: the cable's (half its
    diameter, ``contact.stiffness``), the bullets' their own."""
    n = model.mass.size
    radius = np.full(n, cable_radius)
    stiffness = np.full(n, contact.stiffness)
    radius[model.bullets] = contact.bullet_radius
    stiffness[model.bullets] = contact.bullet_stiffness
    return radius, stiffness
