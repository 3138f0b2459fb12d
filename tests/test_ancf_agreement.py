"""Agreement of the ANCF engine with the mass-spring engine (issue 3).

Both engines model the same cables (E A, rho A, Kelvin-Voigt ``c`` with ``c_a = c l0``) and the same
bullets, so the metrics should agree: maximum area, deployment time and travelling distance within 10 %;
the effective period (the length of the interval above 80 % of the designed area, the most sensitive of
the four) is held to the same band.

The paper's baseline runs on the paper's net (11 x 11 knots, 10 m). An ANCF deployment of that net takes
about a minute here, so the ends of the paper's sweeps (speed 10-28 m/s, angle 35-70 deg, bullet mass
0.4-2.2 kg) run on a 5 x 5-knot net of the same cable (4 m, 16 m^2), which has the same physics at a tenth
of the cost; ``python -m bench.ancf --sweep`` gives the full table on the paper's net.
"""

import pytest

from sim.scenario import Scenario
from sim.simulation import simulate

BAND = 0.10
METRICS = ("max_area", "deployment_time", "travelling_distance", "effective_period")


def _compare(overrides):
    reference = simulate(Scenario(engine="mass_spring").with_overrides(overrides)).metrics
    ancf = simulate(Scenario(engine="ancf").with_overrides(overrides)).metrics
    assert ancf.peak_found and reference.peak_found
    for name in METRICS:
        assert getattr(ancf, name) == pytest.approx(getattr(reference, name), rel=BAND), name
    return ancf


@pytest.mark.slow
def test_baseline_on_the_papers_net():
    ancf = _compare({})
    # The implicit step keeps the energy balance: well inside the driver's runaway bound.
    assert ancf.energy_balance_error < 0.2


SMALL_NET = {"net.knots_per_side": 5}


@pytest.mark.parametrize(
    "overrides",
    [{}, {"bullets.speed": 28.0}, {"bullets.shooting_angle": 35.0}, {"bullets.shooting_angle": 70.0},
     {"bullets.mass": 0.4},
     {"bullets.mass": 2.2}],
    ids=["baseline", "speed-28", "angle-35", "angle-70", "mass-0.4", "mass-2.2"],
)
def test_sweep_ends_on_a_small_net(overrides):
    # mass-0.4 sits at the band's edge: ANCF's effective period 0.0992 s against the mass-spring 0.1101 s at its
    # refined step (9.9 %); the mass-spring period moves by 1 % with the step there (the net's sensitivity),
    # and its result says not converged.
    _compare(SMALL_NET | overrides)
