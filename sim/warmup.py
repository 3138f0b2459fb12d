"""Compile every kernel before the first real run: a tiny run of each registered engine (and of each
mass-spring integrator), once alone (:func:`sim.simulate`) and once in a batch (:func:`sim.simulate_batch`,
the SIMD lanes) for engines that batch. With numba's on-disk cache (``cache=True``, ``NUMBA_CACHE_DIR``)
this loads the compiled code instead, in well under a second.

A service worker calls :func:`warm_up` at start, before it takes a job, so that no job pays for compiling
(and the run time stored for a job is the time it ran); the Docker image runs it at build time so that it
ships the cache (``python -m sim.warmup``).
"""

from __future__ import annotations

import logging
import time

from sim.engines import ENGINES, get_engine
from sim.scenario import Scenario

log = logging.getLogger(__name__)

TINY = {
    "net": {"knots_per_side": 3},
    "numerics": {"t_end": 0.004, "output_interval": 0.002, "snapshot_count": 2},
}
"""A 3 x 3 net for 4 ms: every kernel runs, in milliseconds once compiled."""

VARIANTS = {"mass_spring": [{"numerics": {"integrator": "rk4"}}, {"numerics": {"integrator": "verlet"}}]}
"""Settings that select other compiled kernels of an engine (each warmed up too)."""


def _scenarios(name: str) -> list[Scenario]:
    out = []
    for variant in VARIANTS.get(name, [{}]):
        numerics = {**TINY["numerics"], **variant.get("numerics", {})}
        data = {"engine": name, "net": dict(TINY["net"]), "numerics": numerics}
        out.append(Scenario.model_validate(data))
    return out


def warm_up(engines: list[str] | None = None) -> dict[str, float]:
    """Run the tiny scenarios of ``engines`` (default: every registered one); returns the seconds each
    engine took. An engine whose warm-up fails is logged and skipped (its first job compiles instead)."""
    from sim.simulation import simulate, simulate_batch

    seconds: dict[str, float] = {}
    for name in engines or list(ENGINES):
        started = time.perf_counter()
        try:
            engine = get_engine(name)
            for scenario in _scenarios(name):
                simulate(scenario)
                if engine.min_batch:
                    failed = [r for r in simulate_batch([scenario] * engine.min_batch) if isinstance(r, Exception)]
                    if failed:
                        raise failed[0]
        except Exception:  # noqa: BLE001 - a warm-up never stops a worker from starting
            log.exception("warm-up of the %s engine failed", name)
            continue
        seconds[name] = time.perf_counter() - started
    return seconds


if __name__ == "__main__":
    logging.basicConfig(level=logging.INFO)
    started = time.perf_counter()
    timings = warm_up()
    print(f"kernels ready in {time.perf_counter() - started:.1f} s: "
          + ", ".join(f"{name} {value:.1f} s" for name, value in timings.items()))
