"""Interpolation of the chaser's ephemeris inside an output interval, for both engines' step loops."""

from sim.jit import njit


@njit(cache=True, error_model="numpy")
def hermite_state(p0, v0, p1, v1, h, tau, out_p, out_v):
    """Cubic Hermite interpolation of a state (position ``p`` [m], velocity ``v`` [m/s]) known exactly at both
    ends of an interval of length ``h`` [s], at fraction ``tau`` of it; written into ``out_p``, ``out_v``.
    The arrays are flat: 3 components, or 3 per lane for the batched engine.

    Over a 1 ms interval of a low Earth orbit its position error is ~1e-20 m; the engines use it only to
    evaluate the gravity gradient and the atmosphere's relative velocity.
    """
    t2 = tau * tau
    t3 = t2 * tau
    h00 = 2 * t3 - 3 * t2 + 1
    h10 = t3 - 2 * t2 + tau
    h01 = -2 * t3 + 3 * t2
    h11 = t3 - t2
    d00 = (6 * t2 - 6 * tau) / h
    d10 = 3 * t2 - 4 * tau + 1
    d01 = (-6 * t2 + 6 * tau) / h
    d11 = 3 * t2 - 2 * tau
    for k in range(out_p.shape[0]):
        out_p[k] = h00 * p0[k] + h10 * h * v0[k] + h01 * p1[k] + h11 * h * v1[k]
        out_v[k] = d00 * p0[k] + d10 * v0[k] + d01 * p1[k] + d11 * v1[k]
