"""Physical constants used by every engine (SI units).

Values are those of ``SPEC.md`` section 2 (WGS-84 / EGM-96 class constants).
"""

MU_EARTH = 3.986004418e14
"""Earth's gravitational parameter mu [m^3/s^2]."""

J2_EARTH = 1.08262668e-3
"""Earth's second zonal harmonic J2 [-]."""

R_EARTH = 6378137.0
"""Earth's equatorial radius R_E [m]."""

OMEGA_EARTH = 7.2921159e-5
"""Earth's rotation rate omega_E about the ECI z axis [rad/s]."""

SOLAR_PRESSURE_1AU = 4.56e-6
"""Solar radiation pressure on an absorbing surface at 1 AU, P [N/m^2]."""

ASTRONOMICAL_UNIT = 1.495978707e11
"""Astronomical unit [m]."""
