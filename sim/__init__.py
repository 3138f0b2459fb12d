"""tethernet's simulation library: deployment dynamics of a tethered net for space-debris capture.

    >>> from sim import simulate, Scenario
    >>> result = simulate(Scenario())
    >>> result.metrics.max_area  # m^2

Nothing here imports web, SQL or queue code.
"""

from sim.errors import ScenarioError, SimulationError
from sim.materials import MATERIALS, Material
from sim.result import Metrics, SimulationResult
from sim.scenario import Scenario
from sim.simulate import preflight, simulate, simulate_batch

__all__ = [
    "MATERIALS",
    "Material",
    "Metrics",
    "Scenario",
    "ScenarioError",
    "SimulationError",
    "SimulationResult",
    "preflight",
    "simulate",
    "simulate_batch",
]
