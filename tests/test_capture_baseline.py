"""A scenario without a target runs exactly as before the capture code existed.

The stored values were computed with the code of main at df75dc9 (before sim.capture), with the same numpy
and numba, per CPU type (tests/host_cpu.py): a capture edit that changes one floating-point operation of the
net's path changes the last digits. On a CPU type with no stored values the run is compared with each stored
set within ``OTHER_CPU_TOLERANCE``.
"""

import pytest

from sim import Scenario, simulate
from tests.host_cpu import host_cpu

BEFORE_CAPTURE = {
    "earlier session's machine": {  # the CPU name was not recorded
        "rk4": (99.85444686307505, 0.861447840426071, 4.656666609312014, 0.31117628973164446, 164.95558737170037),
        "verlet": (99.81522577810033, 0.8613417439738409, 4.656093091508019, 0.31043403437809924,
                   165.8561461658453),
    },
    "znver5": {  # PYTHONPATH=<git archive df75dc9 sim> on an AMD EPYC, numpy 2.4.6, numba 0.68.1
        "rk4": (99.85514026133555, 0.8614198735993667, 4.656515431089762, 0.31121806192579327, 164.89525409259824),
        "verlet": (99.81284122864349, 0.8614000044438326, 4.656408025854151, 0.31046049305051404,
                   165.7851909480288),
    },
}
BEFORE_CAPTURE["znver3"] = BEFORE_CAPTURE["znver5"]  # an AMD EPYC without AVX-512 (fifth session): the same bits
# An Intel Emerald Rapids (twentieth session): df75dc9 gives the earlier session's machine's bits there.
BEFORE_CAPTURE["emeraldrapids"] = BEFORE_CAPTURE["earlier session's machine"]

OTHER_CPU_TOLERANCE = 2e-3
"""Relative [-]: the largest round-off floor of these figures (effective period 1.1e-3, reordered sums;
tests/test_kernel_pins.py), which separates two CPU types' bits; the final kinetic energy moved 4e-4 between
the two stored sets."""


def _check(figures, integrator):
    if host_cpu() in BEFORE_CAPTURE:
        assert figures == BEFORE_CAPTURE[host_cpu()][integrator]
        return
    for stored in BEFORE_CAPTURE.values():
        assert figures == pytest.approx(stored[integrator], rel=OTHER_CPU_TOLERANCE)


def _figures(result):
    m = result.metrics
    return (m.max_area, m.deployment_time, m.travelling_distance, m.effective_period,
            float(result.energy["kinetic"][-1]))


def test_baseline_without_target_is_bit_identical_rk4():
    _check(_figures(simulate(Scenario())), "rk4")


def test_baseline_without_target_is_bit_identical_verlet():
    scenario = Scenario().with_overrides({"numerics.integrator": "verlet", "numerics.time_step": 2.5e-5})
    _check(_figures(simulate(scenario)), "verlet")


def test_no_target_has_no_capture_outcome():
    result = simulate(Scenario().with_overrides({"numerics.t_end": 0.2}))
    assert result.metrics.captured is None and result.target is None
