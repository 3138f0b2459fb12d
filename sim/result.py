"""What a run returns: the metrics (a pydantic model, the public contract of every caller) and the time
series and snapshots (numpy arrays, LVLH frame, SI units)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydantic import BaseModel, Field

from sim.accuracy import ABSENT_CHANGE, CAPTURE_FIGURES, METRIC_LIMITS, PEAK_FIGURES
from sim.scenario import Scenario


class Metrics(BaseModel):
    """Scalar outputs of one deployment (SPEC section 7)."""

    max_area: float = Field(..., description="Largest area spanned by the bullets in the first expansion [m^2]")
    deployment_time: float = Field(..., description="Time from the shot to the area's peak [s]")
    travelling_distance: float = Field(..., description="Distance moved by the centre of mass until the peak [m]")
    effective_period: float = Field(
        ..., description="Length of the first interval with the area above the effective threshold [s]"
    )
    effective_start: float | None = Field(None, description="Start of the effective period [s]")
    effective_end: float | None = Field(None, description="End of the effective period [s]")
    effective_threshold: float = Field(..., description="Effective area threshold [m^2]")
    designed_area: float = Field(..., description="Area of the fully open net [m^2]")
    peak_found: bool = Field(..., description="False if the run ended before the area peaked")
    peak_tension: float = Field(..., description="Largest cable tension reached [N]")
    peak_strain: float = Field(..., description="Largest cable strain reached [-]")
    cable_broken: bool = Field(..., description="Whether a cable passed the material's elongation at break")
    energy_balance_error: float = Field(
        ..., description="Largest drift of E_kin + E_el + dissipated - external work, over the initial E_kin [-]"
    )
    com_velocity: tuple[float, float, float] = Field(
        ..., description="Centre-of-mass velocity at the deployment time, LVLH [m/s]"
    )
    com_speed: float = Field(..., description="Magnitude of the centre-of-mass velocity at the deployment time [m/s]")
    net_mass: float = Field(..., description="Mass of the cables (bullets excluded) [kg]")
    total_mass: float = Field(
        ..., description="Mass the engine integrates, net and bullets [kg]: the mass whose centre com and "
        "com_velocity are, so total_mass * com_velocity is the net's momentum. The ANCF engine's consistent mass "
        "is net_mass + 4 bullets; the mass-spring engine's knots (SPEC section 4) give a corner knot its bullet's "
        "mass alone, 4 cable masses below that with one segment per cable (0.1 % of the default run's 4.25 kg)"
    )
    capture_time: float | None = Field(
        None, description="When the centre of mass reaches the target distance (if one is given) [s]"
    )
    capture_in_window: bool | None = Field(
        None, description="Whether the capture time falls inside the effective period (if a target is given)"
    )
    simulated_time: float = Field(..., description="Simulated time at which the run stopped [s]")
    effective_period_complete: bool = Field(
        True,
        description="False if the area was still above the effective threshold (or still rising towards it) when "
        "the run ended: effective_period is then a lower bound; raise numerics.t_end",
    )
    converged: bool | None = Field(
        None,
        description="Whether the accuracy guarantee held: the four metrics within 0.5 % (area, effective period) "
        "and 1 % (deployment time, travelling distance) of a run at a 4x smaller step, judged by the engine "
        "(energy balance) or, with numerics.verify, by the rerun at half the step; with a target, the runs compared "
        "reached the same capture outcome; and each metric's sampling_error within its limit. False also when it "
        "could not "
        "be established (ANCF without verify, lightly damped cables, incomplete metrics); see docs/simulation.md",
    )
    step_refinements: int = Field(0, description="Times the automatic step was halved to meet the guarantee [-]")
    estimated_error: dict[str, float] | None = Field(
        None,
        description="Each of the four metrics' estimated relative error from the accuracy guarantee's comparisons "
        "(its companion run and, after a refinement, the run it refines; the largest) [-], against its limit ("
        + ", ".join(f"{name} {limit:.1%}" for name, limit in METRIC_LIMITS.items())
        + "): how close to the limit a converged result is. Also the largest tension's and strain's ("
        + ", ".join(PEAK_FIGURES)
        + "; no limit: maxima of a whipping cable's spike, often determined only to 10-25 %) and, with a target, "
        "each capture figure's ("
        + ", ".join(CAPTURE_FIGURES)
        + f"; no limit: only the capture outcome enters the guarantee; {ABSENT_CHANGE:g} where one run has the "
        "figure and the other not, or it is zero in one run only). None when no comparison was made (the engine "
        "could not judge, ANCF, auto_step off)",
    )
    sampling_error: dict[str, float] | None = Field(
        None,
        description="Each of the four metrics' relative change when read from every other stored sample instead of "
        "all (numerics.output_interval doubled; the larger of the two halves) [-]: what the sampling costs it, an "
        "over-estimate where the samples resolve the curve. Above a metric's limit the result is not converged: "
        "reduce numerics.output_interval. None for results stored before it was reported",
    )
    sampling_resolved: bool | None = Field(
        None, description="Whether every one of the four metrics' sampling_error is within its limit (part of "
        "converged); None for results stored before it was reported",
    )
    numerical_error: dict[str, float] | None = Field(
        None,
        description="numerics.verify: relative change of each of the four metrics (and of the largest tension and "
        "strain and, with a target, of each capture figure, as in estimated_error) on halving the step [-]",
    )
    # The capture outcome (sim.capture.outcome; docs/simulation.md): None without a target.
    capture_outcome: str | None = Field(
        None, description="Capture decision with a target: captured, passed, bounced or undecided (t_end first)"
    )
    capture_outcome_confirmed: bool | None = Field(
        None,
        description="With a target: whether every run the result was compared with (its companion run, the run it "
        "refines, the verification rerun) reached the same capture outcome. None without a target or when no "
        "comparison was made (auto_step off without verify, ANCF). converged says it too, with the four metrics' "
        "limits; this says it of the outcome alone, which a capture probability counts",
    )
    captured: bool | None = Field(None, description="Whether the capture rule was met (with a target)")
    captured_time: float | None = Field(
        None, description="Start of the hold window that met the capture rule [s]"
    )
    first_contact_time: float | None = Field(None, description="First contact between net and target [s]")
    area_at_first_contact: float | None = Field(None, description="Bullet area at the first contact [m^2]")
    contact_points_max: int | None = Field(None, description="Most simultaneous contacts (nodes and segments) [-]")
    peak_contact_force: float | None = Field(
        None, description="Largest total normal contact force on the target [N]"
    )
    target_delta_v: float | None = Field(
        None, description="Velocity change of the target's centre from the contact forces [m/s]"
    )
    target_spin_final: float | None = Field(None, description="Target's angular speed at the end [rad/s]")

    def non_finite(self) -> list[str]:
        """The fields holding a NaN or an infinity (a tuple's or a dict's entry counts for its field)."""
        found = []
        for name, value in self:
            values = value.values() if isinstance(value, dict) else value if isinstance(value, tuple) else (value,)
            if any(isinstance(v, float) and not np.isfinite(v) for v in values):
                found.append(name)
        return found


@dataclass
class RunStats:
    engine: str
    wall_time: float
    """Wall-clock time of the integration [s]."""
    steps: int
    time_step: float
    """Integration step actually used [s]."""
    total_wall_time: float | None = None
    """Wall-clock time of every run :func:`sim.simulate` made for this result [s]: itself, its companion, the
    refinements and their companions, the verification rerun (what the result cost; None for a bare
    :func:`sim.driver.run`)."""
    runs: int = 1
    """How many runs :func:`sim.simulate` made for this result [-] (the accuracy guarantee's, see
    :class:`sim.simulation.AccuracyPlan`)."""

    @property
    def spent_wall_time(self) -> float:
        """What the result cost [s]: :attr:`total_wall_time` where :func:`sim.simulate` set it, else the run's
        own :attr:`wall_time`."""
        return self.wall_time if self.total_wall_time is None else self.total_wall_time


@dataclass
class SimulationResult:
    """Result of :func:`sim.simulate`.

    Time series are sampled every ``numerics.output_interval`` from the shot (t = 0). Positions are LVLH,
    relative to the chaser's centre of mass.

    Attributes
    ----------
    time : (T,) [s]
    area, area_rate : (T,) [m^2], [m^2/s]
    com, com_velocity : (T, 3) [m], [m/s]
    bullets : (T, 4, 3) [m]
    tension, strain : (T,) largest cable tension [N] and strain [-] over each output interval
    energy : dict of (T,) arrays [J]: kinetic, elastic, dissipated, external_work
    snapshot_time : (S,) [s]
    snapshots : (S, P, 3) [m] points of the net (knots, and interior points of the cables)
    polylines : (C, K) indices into the snapshot points, one polyline per cable, knot to knot
    """

    scenario: Scenario
    metrics: Metrics
    time: np.ndarray
    area: np.ndarray
    area_rate: np.ndarray
    com: np.ndarray
    com_velocity: np.ndarray
    bullets: np.ndarray
    tension: np.ndarray
    strain: np.ndarray
    energy: dict[str, np.ndarray]
    snapshot_time: np.ndarray
    snapshots: np.ndarray
    polylines: np.ndarray
    stats: RunStats
    extras: dict[str, Any] = field(default_factory=dict)
    diagnostics: dict[str, Any] = field(default_factory=dict)
    """Engine-specific figures of the run (``Engine.diagnostics``), e.g. ANCF: ``{"newton": {...}}``."""
    target: dict[str, np.ndarray] | None = None
    """With a target (T, ...) series: position, velocity (LVLH, [m], [m/s]), attitude (body-to-LVLH quaternion
    w, x, y, z), angular_velocity (body axes, [rad/s]), contact_force (largest total normal force over each
    interval, [N]) and contact_count [-]."""

    def timeseries(self) -> dict[str, np.ndarray]:
        """Flat columns, one array per name, for tables and CSV."""
        columns = {
            "time": self.time,
            "area": self.area,
            "area_rate": self.area_rate,
            "com_x": self.com[:, 0],
            "com_y": self.com[:, 1],
            "com_z": self.com[:, 2],
            "com_vx": self.com_velocity[:, 0],
            "com_vy": self.com_velocity[:, 1],
            "com_vz": self.com_velocity[:, 2],
        }
        for b in range(self.bullets.shape[1]):
            for k, axis in enumerate("xyz"):
                columns[f"bullet{b}_{axis}"] = self.bullets[:, b, k]
        columns["tension"] = self.tension
        columns["strain"] = self.strain
        for name, values in self.energy.items():
            columns[f"energy_{name}"] = values
        if self.target is not None:
            columns["contact_force"] = self.target["contact_force"]
            columns["contact_count"] = self.target["contact_count"]
            for k, axis in enumerate("xyz"):
                columns[f"target_{axis}"] = self.target["position"][:, k]
            for k, axis in enumerate("wxyz"):
                columns[f"target_q{axis}"] = self.target["attitude"][:, k]
        return columns

    def to_dict(self, include_series: bool = True, include_snapshots: bool = True) -> dict[str, Any]:
        """JSON-ready dictionary (lists of floats); the shape of ``tethernet run --json``."""
        out: dict[str, Any] = {
            "engine": self.stats.engine,
            "metrics": self.metrics.model_dump(mode="json"),
            "stats": {
                "wall_time": self.stats.wall_time,
                "total_wall_time": self.stats.total_wall_time,
                "runs": self.stats.runs,
                "steps": self.stats.steps,
                "time_step": self.stats.time_step,
            },
            "scenario": self.scenario.model_dump(mode="json"),
            "diagnostics": self.diagnostics,
        }
        if include_series:
            out["timeseries"] = {name: values.tolist() for name, values in self.timeseries().items()}
        if include_snapshots:
            out["snapshots"] = {
                "time": self.snapshot_time.tolist(),
                "points": np.round(self.snapshots, 6).tolist(),
                "polylines": self.polylines.tolist(),
            }
        return out
