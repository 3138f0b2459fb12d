"""tethernet's simulation library: deployment dynamics of a tethered net for space-debris capture.

    >>> from sim import simulate, Scenario
    >>> result = simulate(Scenario())
    >>> result.metrics.max_area  # m^2

Nothing here imports web, SQL or queue code. ``simulate``, ``simulate_batch`` and ``preflight`` import
:mod:`sim.simulation`, and with it the compiled kernels, on first use (:mod:`sim.lazy`).
"""

from sim.errors import ScenarioError, SimulationError
from sim.lazy import lazy_exports
from sim.materials import MATERIALS, Material
from sim.result import Metrics, SimulationResult
from sim.scenario import Scenario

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

__getattr__, __dir__ = lazy_exports(globals(), {
    "preflight": "sim.simulation",
    "simulate": "sim.simulation",
    "simulate_batch": "sim.simulation",
})
