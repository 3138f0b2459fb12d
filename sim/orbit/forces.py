"""Point-wise accelerations of the environment (SPEC section 2). Plain float kernels, compiled with numba
so that the engines call them in their inner loops without allocating, and callable from Python as they are.

Each function takes ECI coordinates as scalars ``x, y, z`` [m] (and velocity ``vx, vy, vz`` [m/s]) and
returns an acceleration [m/s^2] as a tuple ``(ax, ay, az)``.

They are compiled without LLVM's SLP vectoriser, before the mass-spring kernels that use it
(:func:`sim.orbit.node_forces.compile_without_slp`): the kernels pack 8 nodes' copies of them together.
"""

import math

from sim.constants import J2_EARTH, MU_EARTH, OMEGA_EARTH, R_EARTH
from sim.jit import njit


@njit(cache=True, error_model="numpy")
def two_body(x: float, y: float, z: float, mu: float = MU_EARTH) -> tuple[float, float, float]:
    """Central gravity ``-mu r / |r|^3`` (the paper's Eq. 4)."""
    r2 = x * x + y * y + z * z
    factor = -mu / (r2 * math.sqrt(r2))
    return factor * x, factor * y, factor * z


@njit(cache=True, error_model="numpy")
def j2(
    x: float, y: float, z: float, mu: float = MU_EARTH, j2_coefficient: float = J2_EARTH, radius: float = R_EARTH
) -> tuple[float, float, float]:
    """Acceleration of the J2 zonal term (Vallado eq. 8-30, ECI with z along the Earth's axis)."""
    r2 = x * x + y * y + z * z
    factor = -1.5 * j2_coefficient * mu * radius * radius / (r2 * r2 * math.sqrt(r2))
    z2 = 5.0 * z * z / r2
    return factor * x * (1.0 - z2), factor * y * (1.0 - z2), factor * z * (3.0 - z2)


@njit(cache=True, error_model="numpy")
def drag(
    x: float, y: float, z: float, vx: float, vy: float, vz: float, ballistic: float, rho: float,
    omega_earth: float = OMEGA_EARTH,
) -> tuple[float, float, float]:
    """Drag ``-1/2 rho |v_rel| v_rel Cd A / m`` in an atmosphere co-rotating with the Earth.

    ``ballistic`` is ``Cd A / m`` [m^2/kg]; ``rho`` the local density [kg/m^3]; ``v_rel = v - w_E x r``.
    """
    ux = vx + omega_earth * y
    uy = vy - omega_earth * x
    speed = math.sqrt(ux * ux + uy * uy + vz * vz)
    factor = -0.5 * rho * ballistic * speed
    return factor * ux, factor * uy, factor * vz


@njit(cache=True, error_model="numpy")
def in_shadow(x: float, y: float, z: float, sx: float, sy: float, sz: float, radius: float = R_EARTH) -> bool:
    """Cylindrical Earth shadow: behind the Earth and within R_E of the Earth-Sun line (``s`` a unit vector
    towards the Sun)."""
    along = x * sx + y * sy + z * sz
    px = x - along * sx
    py = y - along * sy
    pz = z - along * sz
    # Both tests, without an early return: the batched engine evaluates this for 8 lanes side by side.
    return (along < 0.0) & (px * px + py * py + pz * pz < radius * radius)


@njit(cache=True, error_model="numpy")
def solar_radiation(
    sx: float, sy: float, sz: float, pressure: float, reflective_area_over_mass: float
) -> tuple[float, float, float]:
    """Cannonball SRP ``-P Cr A / m s_hat``, pushing away from the Sun.

    ``s`` is the unit vector towards the Sun; ``pressure`` [N/m^2] is already scaled to the Sun distance;
    ``reflective_area_over_mass`` is ``Cr A / m`` [m^2/kg].
    """
    factor = -pressure * reflective_area_over_mass
    return factor * sx, factor * sy, factor * sz
