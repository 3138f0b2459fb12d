"""Closest points between the target's surface and a point or a segment, in body axes (compiled kernels).

Shapes (``SHAPE_*``) with their parameters ``dims`` [m]: sphere (R, -, -); cylinder of radius R and
half-length H along body z (R, H, -); box of half edges (a, b, c). Every function works with the signed
distance ``f`` of the surface (negative inside), whose gradient is the outward unit normal. ``f`` is
convex for a convex body, so along a segment it has one minimum: this is what makes the segment test cheap
(the end points' normals decide whether the minimum is inside the segment at all).
"""

import math

from numba import njit

SHAPE_SPHERE, SHAPE_CYLINDER, SHAPE_BOX = 0, 1, 2
SHAPES = {"sphere": SHAPE_SPHERE, "cylinder": SHAPE_CYLINDER, "box": SHAPE_BOX}

SEGMENT_BISECTIONS = 40
"""Bisections of the closest-point parameter on a cylinder or box (1e-12 of the segment) [-]."""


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
def segment_minimum(shape, dims, ax, ay, az, bx, by, bz, reach):
    """Parameter t in [0, 1] of the point of segment a-b (body axes) closest to the surface (smallest signed
    distance), or -1 when no point of the segment comes within ``reach`` [m] of the surface.

    Sphere: the projection of the centre, clamped. Cylinder and box: the end points' directional derivatives
    ``g = n . (b - a)`` first (convexity: g(0) >= 0 puts the minimum at a, g(1) <= 0 at b; otherwise the
    tangents at both ends, crossing, bound it from below), then bisection on the sign of g, which increases
    with t.
    """
    dx = bx - ax
    dy = by - ay
    dz = bz - az
    if shape == SHAPE_SPHERE:
        length2 = dx * dx + dy * dy + dz * dz
        t = 0.0 if length2 < 1e-300 else min(max(-(ax * dx + ay * dy + az * dz) / length2, 0.0), 1.0)
        px = ax + t * dx
        py = ay + t * dy
        pz = az + t * dz
        return t if math.sqrt(px * px + py * py + pz * pz) - dims[0] < reach else -1.0
    fa, nax, nay, naz = point_distance(shape, dims, ax, ay, az)
    ga = nax * dx + nay * dy + naz * dz
    if ga >= 0.0:
        return 0.0 if fa < reach else -1.0
    fb, nbx, nby, nbz = point_distance(shape, dims, bx, by, bz)
    gb = nbx * dx + nby * dy + nbz * dz
    if gb <= 0.0:
        return 1.0 if fb < reach else -1.0
    crossing = (fb - gb - fa) / (ga - gb)
    if fa + crossing * ga >= reach:
        return -1.0
    lo = 0.0
    hi = 1.0
    for _ in range(SEGMENT_BISECTIONS):
        t = 0.5 * (lo + hi)
        _, nx, ny, nz = point_distance(shape, dims, ax + t * dx, ay + t * dy, az + t * dz)
        if nx * dx + ny * dy + nz * dz > 0.0:
            hi = t
        else:
            lo = t
    return 0.5 * (lo + hi)
