"""The layout of the rows of scalar measurements that the engines' kernels write, one row per output sample,
and the kernel-side writer of a row.

Kept apart from :mod:`sim.driver` (which reads the rows) so that the kernels and the driver do not import
each other; this module imports nothing of the project but numba's decorator (:mod:`sim.jit`).
"""

from sim.jit import njit

SAMPLE_KINETIC, SAMPLE_ELASTIC, SAMPLE_DISSIPATED, SAMPLE_WORK, SAMPLE_TENSION, SAMPLE_STRAIN = range(6)
SAMPLE_SIZE = 6


@njit(cache=True)
def write_sample(rows, s, kinetic, elastic, dissipated, work, tension, strain):
    """Write sample ``s`` into the kernel rows (``SAMPLE_*`` layout): energies [J], largest tension [N] and
    strain [-] over the interval."""
    rows[s, SAMPLE_KINETIC] = kinetic
    rows[s, SAMPLE_ELASTIC] = elastic
    rows[s, SAMPLE_DISSIPATED] = dissipated
    rows[s, SAMPLE_WORK] = work
    rows[s, SAMPLE_TENSION] = tension
    rows[s, SAMPLE_STRAIN] = strain
