"""The mass-spring engine for many scenarios at once: groups of scenarios that share the net's topology, the
integrator and the step run ``LANES`` (8) at a time in the lane kernels (:mod:`sim.massspring.lane_kernel`),
one :class:`sim.driver.RunLoop` per lane, so that each lane stops, samples and reports exactly as
:func:`sim.simulate` of its scenario; a finished lane takes the group's next scenario.
"""

import time as wallclock

import numpy as np

from sim.driver import RunLoop, Samples
from sim.engines import get_engine
from sim.environment import run_environment
from sim.massspring.kernel import CARRY_SIZE, METHOD_RK4, METHOD_VERLET
from sim.massspring.lane_kernel import advance
from sim.massspring.lane_ops import LANES, slp_vectorize
from sim.sample_rows import SAMPLE_SIZE

__all__ = ["LANES", "MIN_GROUP", "group_key", "run_lanes"]

MIN_GROUP = 0
"""Smallest group of compatible scenarios run in lanes (``MassSpringEngine.min_batch``); 0: none, every
scenario runs in the scalar kernel, which gives the same bits. The lanes paid while the scalar kernel was a
plain loop; since the scalar kernel works on 8 springs or nodes per instruction too (issue 13) and its sample
loop lost numba's reference counting (``kernel._advance_samples``), a lane-step costs what 8 scalar steps
cost, and groups lose their ragged ends on top. Measured on an AMD znver5 (AVX-512), quiet, one process, CPU
time of ``simulate_batch`` on 96 varied scenarios (``bench.simulation.varied_scenarios``), medians of 2
alternating calls: 12.41 s without lanes, 13.70 s with groups from 12, 14.25 s from 8, 15.77 s from 6 (the
earlier default here: 1.27x). Per net-step, 16 lanes for 0.3 s took 3.9 us against 4.5 us for the scalar
kernel on two of the same scenarios (``bench/_lanes_run.py``): the groups' idle lanes take the rest. On AVX2
(znver3, the seventh session) groups from 8 took 0.91x of no lanes when the scalar kernel was 1.4x slower
than now against 1.1x for the lanes, so they lose there too (not measured again). Tests and benchmarks set
``min_batch`` to run the lanes, which stay bit-identical to ``simulate``."""


def group_key(scenario) -> tuple | None:
    """What scenarios must share to run in the same lanes (the engine's ``batch_key``), or None if this one
    cannot run in lanes."""
    return get_engine(scenario.engine).batch_key(scenario)


class _Lanes:
    """The lane-shaped state and parameters of one group, and the run of each occupied lane."""

    def __init__(self, first_stepper, method: int, interval: float):
        m = first_stepper.model
        n, s = m.mass.size, m.springs.shape[0]
        self.method = method
        self.interval = interval
        self.steps_per_sample = first_stepper.steps_per_sample
        self.springs = m.springs
        self.bullets = m.bullets
        self.pos = np.zeros((n, 3, LANES))
        self.vel = np.zeros((n, 3, LANES))
        self.acc = np.zeros((n, 3, LANES))
        self.carry = np.zeros((CARRY_SIZE, LANES))
        self.mass = np.ones((n, LANES))
        self.ballistic = np.zeros((n, LANES))
        self.reflective = np.zeros((n, LANES))
        self.rest = np.ones((s, LANES))
        self.stiffness = np.zeros((s, LANES))
        self.damping = np.zeros((s, LANES))
        self.env = np.zeros((first_stepper.env.size, LANES))
        self.runs: list = [None] * LANES
        self.model = (
            self.mass, self.springs, self.rest, self.stiffness, self.damping, self.ballistic, self.reflective,
            self.env,
        )

    def compatible(self, stepper) -> bool:
        m = stepper.model
        return (
            stepper.steps_per_sample == self.steps_per_sample
            and m.springs.shape == self.springs.shape and np.array_equal(m.springs, self.springs)
            and np.array_equal(m.bullets, self.bullets)
        )

    def load(self, q: int, stepper) -> None:
        """Put ``stepper``'s net and state into lane ``q``."""
        m = stepper.model
        self.pos[:, :, q] = stepper.position
        self.vel[:, :, q] = stepper.velocity
        self.acc[:, :, q] = 0.0
        self.carry[:, q] = 0.0
        self.mass[:, q] = m.mass
        self.ballistic[:, q] = m.ballistic
        self.reflective[:, q] = m.reflective
        self.rest[:, q] = m.rest_length
        self.stiffness[:, q] = m.stiffness
        self.damping[:, q] = m.damping
        self.env[:, q] = stepper.env


class _LaneRun:
    def __init__(self, index, stepper, environment, loop):
        self.index = index
        self.stepper = stepper
        self.environment = environment
        self.loop = loop
        self.cost = 0.0


def run_lanes(members, outcomes) -> list:
    """Run ``members`` [(index, scenario)] of one group in lanes; record each outcome in ``outcomes`` (a
    :class:`sim.simulation.BatchOutcomes`) as soon as its lane has it, and ask it between chunks of steps which
    runs to stop. Returns the members that turned out incompatible with the group (to be run alone)."""
    pending = list(reversed(members))
    alone = []
    lanes = None

    def start_next():
        while pending:
            index, scenario = pending.pop()
            if outcomes.take_stopped(index):
                continue
            try:
                environment = run_environment(scenario)
                stepper = get_engine(scenario.engine).stepper(scenario, environment)
            except Exception as error:  # noqa: BLE001 - reported for this scenario, as simulate() would raise it
                outcomes.record(index, error)
                continue
            nonlocal lanes
            if lanes is None:
                method = {"rk4": METHOD_RK4, "verlet": METHOD_VERLET}[scenario.numerics.integrator]
                lanes = _Lanes(stepper, method, scenario.numerics.output_interval)
            if not lanes.compatible(stepper):
                alone.append((index, scenario))
                continue
            loop = RunLoop(scenario, environment, stepper.initial(),
                           progress=lambda fraction, index=index: outcomes.advanced(index, fraction))
            return _LaneRun(index, stepper, environment, loop)
        return None

    def release(q: int) -> None:
        """Lane ``q``'s run has its outcome: load the group's next scenario into the lane."""
        lanes.runs[q] = None
        following = start_next()
        if following is not None:
            lanes.load(q, following.stepper)
            lanes.runs[q] = following

    # Fill the lanes; lanes left empty carry a copy of the first lane, unobserved.
    for q in range(LANES):
        run = start_next()
        if run is None:
            break
        lanes.load(q, run.stepper)
        lanes.runs[q] = run
    if lanes is None or all(r is None for r in lanes.runs):
        return alone
    filler = next(r for r in lanes.runs if r is not None)
    for q in range(LANES):
        if lanes.runs[q] is None:
            lanes.load(q, filler.stepper)

    n = lanes.pos.shape[0]
    completed = np.zeros(LANES, dtype=np.int64)
    while any(r is not None for r in lanes.runs):
        # Between chunks of steps: the caller may stop some runs (cancelled, over a time limit).
        stops = outcomes.stops({r.index: r.cost for r in lanes.runs if r is not None})
        for q in range(LANES):
            run = lanes.runs[q]
            if run is not None and run.index in stops:
                outcomes.record(run.index, stops[run.index])
                release(q)
        if all(r is None for r in lanes.runs):
            break
        started = wallclock.perf_counter()
        active = [q for q in range(LANES) if lanes.runs[q] is not None]
        counts = {q: lanes.runs[q].loop.chunk_count() for q in active}
        count = max(counts.values())
        eph_r = np.empty((count + 1, 3, LANES))
        eph_v = np.empty((count + 1, 3, LANES))
        for q in active:
            loop = lanes.runs[q].loop
            r, v = lanes.runs[q].environment.ephemeris(loop.chunk_times())
            c = counts[q]
            eph_r[: c + 1, :, q] = r
            eph_v[: c + 1, :, q] = v
            eph_r[c + 1 :, :, q] = r[-1]  # beyond this lane's end: samples computed and discarded
            eph_v[c + 1 :, :, q] = v[-1]
        for q in range(LANES):
            if lanes.runs[q] is None:
                eph_r[:, :, q] = eph_r[:, :, active[0]]
                eph_v[:, :, q] = eph_v[:, :, active[0]]
        out_bp = np.empty((LANES, count, 4, 3))
        out_bv = np.empty((LANES, count, 4, 3))
        out_com = np.empty((LANES, count, 3))
        out_cv = np.empty((LANES, count, 3))
        out_sc = np.empty((LANES, count, SAMPLE_SIZE))
        out_pts = np.empty((LANES, count, n, 3))
        with slp_vectorize():
            advance(
                lanes.method, lanes.pos, lanes.vel, lanes.acc, lanes.carry, eph_r, eph_v, lanes.interval,
                lanes.steps_per_sample, lanes.model, lanes.bullets, out_bp, out_bv, out_com, out_cv, out_sc,
                out_pts, completed,
            )
        share = (wallclock.perf_counter() - started) / len(active)
        for q in active:
            run = lanes.runs[q]
            c = counts[q]
            samples = Samples(
                bullet_position=out_bp[q, :c], bullet_velocity=out_bv[q, :c], com=out_com[q, :c],
                com_velocity=out_cv[q, :c], kinetic=None, elastic=None, dissipated=None, external_work=None,
                tension=None, strain=None, points=out_pts[q, :c],
            )
            samples.take_scalars(out_sc[q, :c])
            tick = wallclock.perf_counter()
            try:
                run.loop.accept(samples, min(int(completed[q]), c))
            except Exception as error:  # noqa: BLE001 - this lane's failure, the others go on
                outcomes.record(run.index, error)
                release(q)
                continue
            run.cost += share + wallclock.perf_counter() - tick
            if run.loop.finished:
                # Where a lane finishes: its result is delivered now, before the other lanes go on.
                outcomes.record(run.index, run.loop.result(run.stepper, run.cost))
                release(q)
    return alone
