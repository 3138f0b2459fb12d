"""Compile every kernel before the first real run: a tiny run of each registered engine (and of each
mass-spring integrator), once alone (:func:`sim.simulate`) and once in a batch (:func:`sim.simulate_batch`,
the SIMD lanes) for engines that batch. With numba's on-disk cache (``cache=True``, ``NUMBA_CACHE_DIR``)
this loads the compiled code instead, in well under a second.

A service worker calls :func:`warm_up_in_processes` at start, before it takes a job, so that no job pays for
compiling (and the run time stored for a job is the time it ran); the Docker image runs it at build time so
that it ships the cache (``python -m sim.warmup``), and so does the test suite before its first test.
"""

from __future__ import annotations

import logging
import subprocess
import sys
import time

from sim.cores import usable_cores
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


_ONE_ENGINE = "import sys; from sim.warmup import warm_up; sys.exit(0 if sys.argv[1] in warm_up([sys.argv[1]]) else 1)"


def compile_in_processes(engines: list[str] | None = None) -> list[str]:
    """Compile (or load) each engine's kernels into numba's on-disk cache in a process of its own, all at once,
    one per core at most; returns the engines whose process failed. Each engine compiles alone in one process
    (numba compiles on one thread), so on two cores the mass-spring and ANCF kernels compile side by side. Not
    split further: the mass-spring integrators share most of their compiled code (RK4 alone 39.4 s, Verlet alone
    42.3 s from an empty cache), and the three processes side by side took 52.8 s against the two's 45 s."""
    names = engines or list(ENGINES)
    cores = usable_cores()
    failed = []
    for first in range(0, len(names), cores):
        group = names[first:first + cores]
        processes = {name: subprocess.Popen([sys.executable, "-c", _ONE_ENGINE, name]) for name in group}
        failed += [name for name, process in processes.items() if process.wait() != 0]
    return failed


def warm_up_in_processes(engines: list[str] | None = None) -> dict[str, float]:
    """:func:`warm_up`, with the compiling done first by :func:`compile_in_processes` where numba's cache is
    empty and there is more than one core: this process then loads the kernels from the cache. A first start on
    two cores took the sum of the engines' compile times and takes about the longest one (sixteenth session;
    the figures are in README's quick start). With a cache already filled the processes would only load it
    twice (a warm start 1.7-2.1 -> 3.4-3.8 s, measured), so they are not started. An engine whose process
    failed compiles here, or fails here as it would have."""
    import numba

    from sim.jit import cache_is_empty

    if usable_cores() > 1 and not numba.config.DISABLE_JIT and len(engines or ENGINES) > 1 and cache_is_empty():
        failed = compile_in_processes(engines)
        if failed:
            log.warning("compiling the kernels of %s in a process of its own failed; compiling here",
                        ", ".join(failed))
    return warm_up(engines)


if __name__ == "__main__":
    logging.basicConfig(level=logging.INFO)
    started = time.perf_counter()
    timings = warm_up_in_processes()
    print(f"kernels ready in {time.perf_counter() - started:.1f} s: "
          + ", ".join(f"{name} {value:.1f} s" for name, value in timings.items()))
