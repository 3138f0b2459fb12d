"""The run loop shared by both engines: chunks of output samples, progress, early stop, blow-up checks,
and the assembly of the result (LVLH conversion, metrics).

An engine supplies a :class:`Stepper`; everything an engine does not need to know lives here, once.
"""

from __future__ import annotations

import math
import time as wallclock
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from sim.engines import ENGINES
from sim.environment import RunEnvironment, run_environment
from sim.errors import SimulationError
from sim.metrics import bullet_area, bullet_area_rate, capture_time, deployment_metrics, first_expansion_end
from sim.net import travelling_direction
from sim.orbit.frames import eci_relative_to_lvlh
from sim.result import Metrics, RunStats, SimulationResult
from sim.sample_rows import (
    SAMPLE_DISSIPATED,
    SAMPLE_ELASTIC,
    SAMPLE_KINETIC,
    SAMPLE_STRAIN,
    SAMPLE_TENSION,
    SAMPLE_WORK,
)
from sim.scenario import Scenario

ProgressCallback = Callable[[float], None]
"""Called with the fraction of ``numerics.t_end`` simulated so far (0 to 1)."""

CHUNK_SIMULATED_TIME = 0.05
"""Simulated time between progress reports and early-stop checks [s]."""

SNAPSHOT_OVERSAMPLING = 4
"""Frames kept per requested snapshot while running, to choose evenly spaced ones at the end."""

ENERGY_RUNAWAY = 0.5
"""Energy-balance drift, relative to the initial kinetic energy, taken as a numerical blow-up [-]."""


@dataclass
class Samples:
    """Output samples of a stretch of the run, relative ECI (the stepper's frame)."""

    bullet_position: np.ndarray  # (S, 4, 3) [m]
    bullet_velocity: np.ndarray  # (S, 4, 3) [m/s]
    com: np.ndarray  # (S, 3) [m]
    com_velocity: np.ndarray  # (S, 3) [m/s]
    kinetic: np.ndarray  # (S,) [J]
    elastic: np.ndarray  # (S,) [J]
    dissipated: np.ndarray  # (S,) [J], since the shot
    external_work: np.ndarray  # (S,) [J], since the shot
    tension: np.ndarray  # (S,) largest over the interval before the sample [N]
    strain: np.ndarray  # (S,) largest over the interval before the sample [-]
    points: np.ndarray  # (S, P, 3) snapshot points [m]
    target: np.ndarray | None = None  # (S, 16) body state of a target (sim.capture.rigid_body.BODY_*)
    contact: np.ndarray | None = None  # (S, 4) contact rows of a target (sim.capture.coupling.C_*)

    @classmethod
    def allocate(cls, count: int, point_count: int) -> Samples:
        """Uninitialised buffers for ``count`` samples of ``point_count`` snapshot points."""
        return cls(
            bullet_position=np.empty((count, 4, 3)),
            bullet_velocity=np.empty((count, 4, 3)),
            com=np.empty((count, 3)),
            com_velocity=np.empty((count, 3)),
            kinetic=np.empty(count),
            elastic=np.empty(count),
            dissipated=np.empty(count),
            external_work=np.empty(count),
            tension=np.empty(count),
            strain=np.empty(count),
            points=np.empty((count, point_count, 3)),
        )

    def take_scalars(self, rows: np.ndarray) -> None:
        """Set the scalar series from kernel rows (``SAMPLE_*`` layout), (S, SAMPLE_SIZE)."""
        self.kinetic = rows[:, SAMPLE_KINETIC]
        self.elastic = rows[:, SAMPLE_ELASTIC]
        self.dissipated = rows[:, SAMPLE_DISSIPATED]
        self.external_work = rows[:, SAMPLE_WORK]
        self.tension = rows[:, SAMPLE_TENSION]
        self.strain = rows[:, SAMPLE_STRAIN]


class Stepper(Protocol):
    """What an engine provides to :func:`run`."""

    engine: str
    time_step: float
    """Integration step used [s]; divides the output interval."""
    polylines: np.ndarray
    """(C, K) indices into the snapshot points, one polyline per cable."""
    total_mass: float
    """Mass integrated, net and bullets [kg]: the mass whose centre the samples' ``com`` is."""

    def initial(self) -> Samples:
        """The state at the shot as one sample."""

    def advance(self, chaser_r: np.ndarray, chaser_v: np.ndarray, interval: float) -> tuple[Samples, int]:
        """Integrate ``len(chaser_r) - 1`` samples of ``interval`` [s]; the chaser's exact state is given at
        the chunk's sample times, first one the current time. Returns the samples and how many completed
        with a finite state."""


StepperFactory = Callable[[Scenario, RunEnvironment], Stepper]


def run(scenario: Scenario, make_stepper: StepperFactory, progress: ProgressCallback | None = None) -> SimulationResult:
    environment = run_environment(scenario)
    stepper = make_stepper(scenario, environment)
    loop = RunLoop(scenario, environment, stepper.initial(), progress)
    started = wallclock.perf_counter()
    while not loop.finished:
        chaser_r, chaser_v = environment.ephemeris(loop.chunk_times())
        samples, completed = stepper.advance(chaser_r, chaser_v, loop.interval)
        loop.accept(samples, completed)
    return loop.result(stepper, wallclock.perf_counter() - started)


class RunLoop:
    """The bookkeeping of one run between a stepper's chunks: chunk sizes, blow-up checks, snapshot thinning,
    progress and the early stop, then the assembly of the result. :func:`run` drives one; the batched engine
    (:mod:`sim.massspring.batch`) drives one per lane, so that each lane stops exactly where :func:`run`
    would."""

    def __init__(self, scenario: Scenario, environment: RunEnvironment, initial: Samples,
                 progress: ProgressCallback | None = None):
        numerics = scenario.numerics
        self.scenario = scenario
        self.environment = environment
        self.progress = progress
        self.interval = interval = numerics.output_interval
        # t_end bounds the simulated time: the last sample is the last whole interval within it (an interval above
        # t_end is refused by the scenario). A ceiling here ran a t_end of 0.05 s with 0.1 s samples to 0.1 s.
        self.total_samples = max(1, math.floor(numerics.t_end / interval + 1e-9))
        self.per_chunk = max(1, round(CHUNK_SIMULATED_TIME / interval))
        self.snapshot_stride = max(1, self.total_samples // max(1, SNAPSHOT_OVERSAMPLING * numerics.snapshot_count))
        self.threshold = scenario.metrics.effective_area_fraction * scenario.net.designed_area
        self.chunks = [initial]
        self.energy0 = float(initial.kinetic[0] + initial.elastic[0])
        self.scale = max(float(initial.kinetic[0]), 1e-12)
        self.areas = [bullet_area(initial.bullet_position)]
        self.done = 0
        self.finished = False
        self.final_points = None
        self.capture = None
        if initial.target is not None:  # a target: the run goes on until capture is decided (sim.capture)
            from sim.capture.outcome import CaptureTracker

            forward = environment.frames(np.zeros(1))[2][0] @ travelling_direction(scenario)
            self.capture = CaptureTracker(scenario, initial, forward)

    def chunk_count(self) -> int:
        """Samples in the next chunk."""
        return min(self.per_chunk, self.total_samples - self.done)

    def chunk_times(self) -> np.ndarray:
        """Times of the next chunk's samples, the current time first [s]."""
        return (self.done + np.arange(self.chunk_count() + 1)) * self.interval

    def accept(self, samples: Samples, completed: int) -> None:
        """Take the next chunk (``chunk_count()`` samples, ``completed`` of them finite); raises
        :class:`SimulationError` on a blow-up; sets ``finished``."""
        count = self.chunk_count()
        done, interval, scale = self.done, self.interval, self.scale
        if completed < count:
            raise SimulationError(
                "numerical blow-up: the state stopped being finite; reduce numerics.time_step",
                time=(done + completed + 1) * interval,
            )
        balance = samples.kinetic + samples.elastic + samples.dissipated - samples.external_work - self.energy0
        if np.max(np.abs(balance)) > ENERGY_RUNAWAY * scale:
            k = int(np.argmax(np.abs(balance) > ENERGY_RUNAWAY * scale))
            raise SimulationError(
                f"numerical blow-up: the energy balance drifted by {balance[k]:.3g} J "
                f"({abs(balance[k]) / scale:.0%} of the initial kinetic energy); reduce numerics.time_step",
                time=(done + k + 1) * interval,
            )
        if self.capture is not None:
            self.capture.accept(samples, done)
        # Keep every snapshot_stride-th frame, and the latest one (the run may stop after any chunk).
        self.final_points = samples.points[-1].copy()
        keep = ((done + 1 + np.arange(count)) % self.snapshot_stride) == 0
        samples.points = samples.points[keep]
        self.chunks.append(samples)
        self.areas.append(bullet_area(samples.bullet_position))
        self.done = done = done + count
        numerics = self.scenario.numerics
        if self.progress is not None:
            self.progress(min(1.0, done * interval / numerics.t_end))
        if done >= self.total_samples:
            self.finished = True
        elif self.capture is not None:
            self.finished = self.capture.decided
        elif numerics.stop_after_first_expansion:
            area = np.concatenate(self.areas)
            if first_expansion_end(area, self.threshold, numerics.stop_fraction) is not None:
                self.finished = True

    def result(self, stepper: Stepper, wall_time: float) -> SimulationResult:
        """The run's result (``stepper`` gives the engine's name, step and polylines)."""
        chunks, done = self.chunks, self.done
        if done % self.snapshot_stride:
            chunks[-1].points = np.concatenate([chunks[-1].points, self.final_points[None]])
        result = _assemble(
            self.scenario, self.environment, stepper, chunks, self.interval, self.snapshot_stride, wall_time, done
        )
        engine = ENGINES.get(stepper.engine)
        result.diagnostics = engine.diagnostics(stepper) if engine is not None else {}
        return result if self.capture is None else self.capture.finish(result, self.environment)


def metric_definition(scenario: Scenario) -> dict:
    """The keyword arguments of :func:`sim.metrics.deployment_metrics` that the scenario sets."""
    return {"designed_area": scenario.net.designed_area,
            "effective_area_fraction": scenario.metrics.effective_area_fraction,
            "stop_fraction": scenario.numerics.stop_fraction, "peak_window": scenario.metrics.peak_window}


def _concat(chunks: list[Samples], name: str) -> np.ndarray:
    return np.concatenate([getattr(c, name) for c in chunks])


def _assemble(scenario, environment, stepper, chunks, interval, snapshot_stride, wall_time, done):
    time = np.arange(done + 1) * interval
    bullets_rel = _concat(chunks, "bullet_position")
    bullet_vel_rel = _concat(chunks, "bullet_velocity")
    com_rel = _concat(chunks, "com")
    com_vel_rel = _concat(chunks, "com_velocity")
    # Area and its rate are invariant under the rotation to LVLH: compute them in the integration frame.
    area = bullet_area(bullets_rel)
    area_rate = bullet_area_rate(bullets_rel, bullet_vel_rel)

    _, _, rotation, omega = environment.frames(time)
    bullets, _ = eci_relative_to_lvlh(rotation, omega, bullets_rel)
    com, com_velocity = eci_relative_to_lvlh(rotation, omega, com_rel, com_vel_rel)

    frame_index = np.concatenate([[0], np.flatnonzero((np.arange(1, done + 1) % snapshot_stride) == 0) + 1])
    if frame_index[-1] != done:
        frame_index = np.append(frame_index, done)
    points_rel = _concat(chunks, "points")
    count = scenario.numerics.snapshot_count
    if count and points_rel.shape[0]:
        pick = np.unique(np.round(np.linspace(0, points_rel.shape[0] - 1, min(count, points_rel.shape[0]))).astype(int))
        snapshot_time = time[frame_index[pick]]
        snapshots, _ = eci_relative_to_lvlh(rotation[frame_index[pick]], omega[frame_index[pick]], points_rel[pick])
    else:
        snapshot_time = np.zeros(0)
        snapshots = np.zeros((0, points_rel.shape[1] if points_rel.ndim == 3 else 0, 3))

    kinetic = _concat(chunks, "kinetic")
    elastic = _concat(chunks, "elastic")
    dissipated = _concat(chunks, "dissipated")
    work = _concat(chunks, "external_work")
    tension = _concat(chunks, "tension")
    strain = _concat(chunks, "strain")
    balance = kinetic + elastic + dissipated - work
    energy_error = float(np.max(np.abs(balance - balance[0])) / max(kinetic[0], 1e-12))

    found = deployment_metrics(time, area, area_rate, com, com_velocity, **metric_definition(scenario))
    com_velocity_at_peak = np.array(
        [np.interp(found.deployment_time, time, com_velocity[:, k]) for k in range(3)]
    )
    window_complete = found.effective_end is not None or (found.effective_start is None and found.peak_found)
    capture, in_window = None, None
    if scenario.approach.target_distance is not None:
        capture = capture_time(
            time, com, com_velocity, travelling_direction(scenario), scenario.approach.target_distance
        )
        if capture is not None and found.effective_start is not None and found.effective_start <= capture <= (
            found.effective_end or time[-1]
        ):
            in_window = True
        elif window_complete or (
            capture is not None and (found.effective_start is None or capture < found.effective_start)
        ):
            in_window = False
        else:
            in_window = None  # the window was still open when the run ended: not judged on a cut window
    peak_strain = float(strain.max())
    metrics = Metrics(
        max_area=found.max_area,
        deployment_time=found.deployment_time,
        travelling_distance=found.travelling_distance,
        effective_period=found.effective_period,
        effective_start=found.effective_start,
        effective_end=found.effective_end,
        effective_threshold=found.effective_threshold,
        designed_area=scenario.net.designed_area,
        peak_found=found.peak_found,
        peak_tension=float(tension.max()),
        peak_strain=peak_strain,
        cable_broken=peak_strain > scenario.net.material.elongation_at_break,
        energy_balance_error=energy_error,
        com_velocity=tuple(float(x) for x in com_velocity_at_peak),
        com_speed=float(np.linalg.norm(com_velocity_at_peak)),
        net_mass=scenario.net.net_mass,
        total_mass=stepper.total_mass,
        capture_time=capture,
        capture_in_window=in_window,
        simulated_time=float(time[-1]),
        effective_period_complete=window_complete,
    )
    return SimulationResult(
        scenario=scenario,
        metrics=metrics,
        time=time,
        area=area,
        area_rate=area_rate,
        com=com,
        com_velocity=com_velocity,
        bullets=bullets,
        tension=tension,
        strain=strain,
        energy={"kinetic": kinetic, "elastic": elastic, "dissipated": dissipated, "external_work": work},
        snapshot_time=snapshot_time,
        snapshots=snapshots,
        polylines=stepper.polylines,
        stats=RunStats(
            engine=stepper.engine,
            wall_time=wall_time,
            steps=int(round(time[-1] / stepper.time_step)),
            time_step=stepper.time_step,
        ),
    )
