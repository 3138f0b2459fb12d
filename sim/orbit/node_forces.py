"""Environment forces on the net's nodes relative to the chaser, for both engines' inner loops.

``env`` is a float vector of switches and constants (layout ``ENV_*`` below), built once per run by
:func:`sim.environment.run_environment`.
"""

import math

from numba import njit

from sim.constants import R_EARTH
from sim.orbit import forces
from sim.orbit.atmosphere import density

# Layout of the environment vector ``env`` passed to the kernels.
ENV_GRAVITY, ENV_J2, ENV_DRAG, ENV_SRP, ENV_ECLIPSE = 0, 1, 2, 3, 4
ENV_CONST = 5  # 5, 6, 7: constant acceleration [m/s^2]
ENV_SUN = 8  # 8, 9, 10: unit vector Earth -> Sun
ENV_SRP_PRESSURE = 11  # radiation pressure at the Sun's distance [N/m^2]
ENV_SIZE = 12


@njit(cache=True, error_model="numpy")
def environment(pos, vel, chaser_r, chaser_v, mass, ballistic, reflective, env, acc):
    """Add the environment's relative acceleration of every node to ``acc`` (n, 3) [m/s^2].

    Returns the power of these forces on the relative motion [W].
    """
    gravity = env[ENV_GRAVITY] != 0.0
    use_j2 = env[ENV_J2] != 0.0
    use_drag = env[ENV_DRAG] != 0.0
    use_srp = env[ENV_SRP] != 0.0
    use_eclipse = env[ENV_ECLIPSE] != 0.0
    cx, cy, cz = chaser_r[0], chaser_r[1], chaser_r[2]
    gcx = gcy = gcz = 0.0
    if gravity:
        gcx, gcy, gcz = forces.two_body(cx, cy, cz)
        if use_j2:
            jx, jy, jz = forces.j2(cx, cy, cz)
            gcx += jx
            gcy += jy
            gcz += jz
    rho_atm = 0.0
    if use_drag:
        # One density for the whole net: across 10 m the scale height (> 50 km) changes it by < 2e-4.
        rho_atm = density(math.sqrt(cx * cx + cy * cy + cz * cz) - R_EARTH)
    sx, sy, sz = env[ENV_SUN], env[ENV_SUN + 1], env[ENV_SUN + 2]
    pressure = env[ENV_SRP_PRESSURE]
    power = 0.0
    for i in range(pos.shape[0]):
        ax = env[ENV_CONST]
        ay = env[ENV_CONST + 1]
        az = env[ENV_CONST + 2]
        x = cx + pos[i, 0]
        y = cy + pos[i, 1]
        z = cz + pos[i, 2]
        if gravity:
            gx, gy, gz = forces.two_body(x, y, z)
            if use_j2:
                jx, jy, jz = forces.j2(x, y, z)
                gx += jx
                gy += jy
                gz += jz
            ax += gx - gcx
            ay += gy - gcy
            az += gz - gcz
        if use_drag and ballistic[i] > 0.0:
            dx, dy, dz = forces.drag(
                x, y, z, chaser_v[0] + vel[i, 0], chaser_v[1] + vel[i, 1], chaser_v[2] + vel[i, 2],
                ballistic[i], rho_atm,
            )
            ax += dx
            ay += dy
            az += dz
        if use_srp and reflective[i] > 0.0 and not (use_eclipse and forces.in_shadow(x, y, z, sx, sy, sz)):
            px, py, pz = forces.solar_radiation(sx, sy, sz, pressure, reflective[i])
            ax += px
            ay += py
            az += pz
        acc[i, 0] += ax
        acc[i, 1] += ay
        acc[i, 2] += az
        power += mass[i] * (ax * vel[i, 0] + ay * vel[i, 1] + az * vel[i, 2])
    return power
