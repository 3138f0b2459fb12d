"""Closest points between the target's surface and a point or a segment, in body axes (compiled kernels).

Shapes (``SHAPE_*``) with their parameters ``dims`` [m]: sphere (R, -, -); cylinder of radius R and
half-length H along body z (R, H, -); box of half edges (a, b, c). Every function works with the signed
distance ``f`` of the surface (negative inside), whose gradient is the outward unit normal. ``f`` is
convex for a convex body, so along a segment it has one minimum: this is what makes the segment test cheap
(the end points' normals decide whether the minimum is inside the segment at all).
"""

import math

from sim.jit import njit

SHAPE_SPHERE, SHAPE_CYLINDER, SHAPE_BOX = 0, 1, 2
SHAPES = {"sphere": SHAPE_SPHERE, "cylinder": SHAPE_CYLINDER, "box": SHAPE_BOX}

SEGMENT_TOLERANCE = 2.0**-24
"""Width of the final bracket of a segment's contact parameter t (6e-8 of the segment: 60 nm on a 1 m cable,
against penetrations of ~0.1 mm; the normal is blended across it, see sim.capture.contact) [-]: that of 24
bisections, which the safeguarded regula falsi of :func:`segment_excess` reaches in fewer evaluations."""

SEGMENT_ITERATIONS = 64
"""Most evaluations of :func:`segment_excess` [-]: it falls back on bisection after at most a few, so the
bracket is below ``SEGMENT_TOLERANCE`` long before."""


NO_CONTACT_MARGIN = 1e-12
"""How far above ``reach`` [m] the lower bound of a segment's distance must be for the bisection to stop early: far
more than the round-off of the bound, so that a segment it drops is one the full bisection finds out of contact."""


@njit(cache=True, error_model="numpy")
def point_distance(shape, dims, x, y, z):
    """Signed distance [m] of body point (x, y, z) to the surface and the outward unit normal there
    (body axes): (f, nx, ny, nz)."""
    if shape == SHAPE_SPHERE:
        r = math.sqrt(x * x + y * y + z * z)
        if r < 1e-300:
            return -dims[0], 1.0, 0.0, 0.0
        return r - dims[0], x / r, y / r, z / r
    if shape == SHAPE_CYLINDER:
        r = math.sqrt(x * x + y * y)
        if r > 1e-300:
            ux = x / r
            uy = y / r
        else:
            ux = 1.0
            uy = 0.0
        sz = 1.0 if z >= 0.0 else -1.0
        qr = r - dims[0]
        qz = abs(z) - dims[1]
        if qr > 0.0 or qz > 0.0:
            orr = max(qr, 0.0)
            oz = max(qz, 0.0)
            f = math.sqrt(orr * orr + oz * oz)
            return f, orr * ux / f, orr * uy / f, oz * sz / f
        if qr > qz:
            return qr, ux, uy, 0.0
        return qz, 0.0, 0.0, sz
    # box
    sx = 1.0 if x >= 0.0 else -1.0
    sy = 1.0 if y >= 0.0 else -1.0
    sz = 1.0 if z >= 0.0 else -1.0
    qx = abs(x) - dims[0]
    qy = abs(y) - dims[1]
    qz = abs(z) - dims[2]
    if qx > 0.0 or qy > 0.0 or qz > 0.0:
        ox = max(qx, 0.0)
        oy = max(qy, 0.0)
        oz = max(qz, 0.0)
        f = math.sqrt(ox * ox + oy * oy + oz * oz)
        return f, sx * ox / f, sy * oy / f, sz * oz / f
    if qx >= qy and qx >= qz:
        return qx, sx, 0.0, 0.0
    if qy >= qz:
        return qy, 0.0, sy, 0.0
    return qz, 0.0, 0.0, sz


@njit(cache=True, error_model="numpy")
def segment_to_point(pos, a, b, cx, cy, cz):
    """Squared distance [m^2] from point c to the segment between rows ``a`` and ``b`` of ``pos`` (any axes)."""
    ex = pos[b, 0] - pos[a, 0]
    ey = pos[b, 1] - pos[a, 1]
    ez = pos[b, 2] - pos[a, 2]
    ax = pos[a, 0] - cx
    ay = pos[a, 1] - cy
    az = pos[a, 2] - cz
    length2 = ex * ex + ey * ey + ez * ez
    t = 0.0 if length2 < 1e-300 else min(max(-(ax * ex + ay * ey + az * ez) / length2, 0.0), 1.0)
    return (ax + t * ex) ** 2 + (ay + t * ey) ** 2 + (az + t * ez) ** 2


@njit(cache=True, error_model="numpy")
def segment_to_axis(half_length, ax, ay, az, dx, dy, dz):
    """Squared distance [m^2] between the segment a -> a + d and the axis segment of a cylinder (body axes:
    x = y = 0, ``|z| <= half_length``), by the clamped closest points of two segments (Ericson, Real-Time
    Collision Detection, 5.1.9)."""
    # The axis runs from (0, 0, -h) with direction (0, 0, 2h).
    h = half_length
    ez = 2.0 * h
    rx, ry, rz = ax, ay, az + h  # a minus the axis' start
    a = dx * dx + dy * dy + dz * dz  # |d|^2
    e = ez * ez
    f = ez * rz  # axis direction . r
    c = dx * rx + dy * ry + dz * rz
    b = dz * ez  # d . axis direction
    denominator = a * e - b * b
    s = 0.0
    if a > 1e-300 and denominator > 1e-300 * max(a * e, 1.0):
        s = min(max((b * f - c * e) / denominator, 0.0), 1.0)
    t = (b * s + f) / e if e > 0.0 else 0.0
    if t < 0.0:
        t = 0.0
        s = min(max(-c / a, 0.0), 1.0) if a > 1e-300 else 0.0
    elif t > 1.0:
        t = 1.0
        s = min(max((b - c) / a, 0.0), 1.0) if a > 1e-300 else 0.0
    px = rx + s * dx
    py = ry + s * dy
    pz = rz + s * dz - t * ez
    return px * px + py * py + pz * pz


@njit(cache=True, error_model="numpy")
def round_minimum(px, py, pz, dx, dy, dz, slope):
    """Parameter t of the stationary point of ``h(t) = |p + t d| + slope t`` (p, d [m]; ``slope`` [m]), the
    distance to an axis or a centre along a segment plus a linear term, in closed form; or -1 if there is
    none to trust (``|slope|`` not well below ``|d|``: a segment far shorter than its ends' penetrations).

    ``h'(t) = u / (2 |p + t d|) + slope`` with ``u = 2 (p + t d) . d``; and ``4 A |p + t d|^2 = u^2 + D``
    with ``A = |d|^2``, ``D = 4 |p x d|^2``, so ``h' = 0`` is ``u = -slope sqrt(D / (A - slope^2))``: one square
    root instead of :func:`segment_excess`'s search, and exact to round-off. Pass zero z components for the
    distance to the z axis."""
    a = dx * dx + dy * dy + dz * dz
    room = a - slope * slope
    if not room > 1e-6 * a:
        return -1.0
    cx = py * dz - pz * dy
    cy = pz * dx - px * dz
    cz = px * dy - py * dx
    u = -slope * 2.0 * math.sqrt((cx * cx + cy * cy + cz * cz) / room)
    return (u - 2.0 * (px * dx + py * dy + pz * dz)) / (2.0 * a)


@njit(cache=True, error_model="numpy")
def segment_excess(shape, dims, ax, ay, az, dx, dy, dz, fa, nax, nay, naz, fb, nbx, nby, nbz, slope, reach):
    """Parameter t in (0, 1) of segment a -> a + d (body axes) minimising ``h(t) = f(t) + slope t``, or -1 if
    the minimum is at an end or ``h`` stays above ``reach`` [m] (no contact possible); and the final bracket
    (lo, hi) of t, across which ``h'`` changes sign (at an edge of a box or cylinder, ``f``'s gradient jumps
    there, and the contact's normal is the combination of both sides that makes ``h'`` vanish; lo = hi = t
    where the minimum is on a smooth part of the surface).

    ``f`` is the signed distance (convex for a convex body, so ``h`` is too); ``fa, na`` and ``fb, nb`` its
    values and normals at the ends. Convexity decides from the ends alone: ``h'(0) >= 0`` or ``h'(1) <= 0``
    puts the minimum at an end, and the end tangents, crossing, bound it from below. Otherwise, on a sphere,
    and on a cylinder where the minimum lies on its side, ``f`` is the distance to the centre or the axis less
    the radius, and :func:`round_minimum` gives t in closed form (on a cylinder ``f`` is at least that of its
    side everywhere, so a side minimum where the side is the surface is the minimum). Else (a box; a
    cylinder's caps and rims) the root of ``h'(t) = n(t) . d + slope`` (increasing in t) is bracketed to
    ``SEGMENT_TOLERANCE``, stopped early (-1) once the tangents at the bracket's ends put ``h`` above
    ``reach`` (most segments near a body miss it).
    """
    ga = nax * dx + nay * dy + naz * dz + slope
    gb = nbx * dx + nby * dy + nbz * dz + slope
    if ga >= 0.0 or gb <= 0.0:
        return -1.0, 0.0, 0.0
    crossing = (fb + slope - gb - fa) / (ga - gb)
    if fa + crossing * ga >= reach:
        return -1.0, 0.0, 0.0
    # Kept for speed beside the search (the same contacts, t exact to round-off instead of to SEGMENT_TOLERANCE):
    # the baseline's 4.5 m runs, CPU per step against the search alone, 4 and 6 alternating rounds of fresh
    # processes (python -m bench.capture --baseline): sphere 0.966x and 0.936x, tumbling cylinder 0.935x and 0.954x.
    if shape == SHAPE_SPHERE:
        t = round_minimum(ax, ay, az, dx, dy, dz, slope)
        if 0.0 < t < 1.0:
            return t, t, t
    elif shape == SHAPE_CYLINDER:
        t = round_minimum(ax, ay, 0.0, dx, dy, 0.0, slope)
        if 0.0 < t < 1.0:
            x = ax + t * dx
            y = ay + t * dy
            qz = abs(az + t * dz) - dims[1]
            if qz <= 0.0 and qz <= math.sqrt(x * x + y * y) - dims[0]:
                return t, t, t
    return bracketed_minimum(shape, dims, ax, ay, az, dx, dy, dz, fa, ga, fb, gb, slope, reach)


@njit(cache=True, error_model="numpy")
def bracketed_minimum(shape, dims, ax, ay, az, dx, dy, dz, fa, ga, fb, gb, slope, reach):
    """:func:`segment_excess`'s search, for any shape: (t, lo, hi) with the root of ``h'`` bracketed in
    (lo, hi) to ``SEGMENT_TOLERANCE``, or -1 once no contact is possible; ``ga = h'(0) < 0 < gb = h'(1)``."""
    lo = 0.0
    hi = 1.0
    h_lo, g_lo = fa, ga
    h_hi, g_hi = fb + slope, gb
    # Regula falsi on h' with the Illinois weights (the end kept twice has its value halved, so both ends
    # converge), its point kept SEGMENT_TOLERANCE / 2 inside the bracket; once two steps did not halve the
    # bracket (an edge of a cylinder, where h' jumps), bisection to the end. Kept for speed: on 200,000 random
    # segments near the surface, 2.5x (sphere) and 1.7x (cylinder) faster than 24 bisections, the same
    # contact decisions and t within 5.9e-8; the baseline's 4.5 m cylinder run 50.1 -> 42.6 us per step.
    w_lo, w_hi = ga, gb
    side = 0
    width_1 = width_2 = math.inf
    bisecting = shape == SHAPE_BOX  # h' is piecewise constant on a box's flat faces: nothing for a secant
    for _ in range(SEGMENT_ITERATIONS):
        width = hi - lo
        if width <= SEGMENT_TOLERANCE:
            break
        bisecting = bisecting or width > 0.5 * width_2
        if bisecting:
            t = 0.5 * (lo + hi)
        else:
            t = (lo * w_hi - hi * w_lo) / (w_hi - w_lo)
            t = min(max(t, lo + 0.5 * SEGMENT_TOLERANCE), hi - 0.5 * SEGMENT_TOLERANCE)
        width_2, width_1 = width_1, width
        f, nx, ny, nz = point_distance(shape, dims, ax + t * dx, ay + t * dy, az + t * dz)
        g = nx * dx + ny * dy + nz * dz + slope
        if g > 0.0:
            hi, h_hi, g_hi = t, f + slope * t, g
            w_hi = g
            if side > 0:
                w_lo *= 0.5
            side = 1
        else:
            lo, h_lo, g_lo = t, f + slope * t, g
            w_lo = g
            if side < 0:
                w_hi *= 0.5
            side = -1
        # The bracket's end tangents bound h from below (convexity): stop as soon as no contact is possible.
        crossing = (h_hi - g_hi * hi - h_lo + g_lo * lo) / (g_lo - g_hi)
        if h_lo + g_lo * (crossing - lo) >= reach + NO_CONTACT_MARGIN:
            return -1.0, 0.0, 0.0
    return 0.5 * (lo + hi), lo, hi
