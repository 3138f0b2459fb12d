"""Static plots of a result (matplotlib, no display needed)."""

from __future__ import annotations

from sim.result import SimulationResult


def plot_area(result: SimulationResult, path: str) -> None:
    """Area against time with the four metrics marked: maximum area and deployment time, the effective
    threshold and period, and the travelling distance in the legend. Written as PNG to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    m = result.metrics
    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=120)
    ax.plot(result.time, result.area, color="tab:blue", label="area spanned by the bullets")
    ax.axhline(m.effective_threshold, color="tab:gray", linestyle="--", linewidth=1,
               label=f"effective threshold {m.effective_threshold:.0f} m$^2$")
    if m.effective_start is not None:
        end = m.effective_end if m.effective_end is not None else float(result.time[-1])
        ax.axvspan(m.effective_start, end, color="tab:green", alpha=0.15,
                   label=f"effective period {m.effective_period:.3f} s")
    ax.axvline(m.deployment_time, color="tab:red", linewidth=1,
               label=f"deployment time {m.deployment_time:.3f} s")
    ax.plot([m.deployment_time], [m.max_area], "o", color="tab:red",
            label=f"maximum area {m.max_area:.2f} m$^2$")
    ax.plot([], [], " ", label=f"travelling distance {m.travelling_distance:.2f} m")
    ax.set_xlabel("time since the shot [s]")
    ax.set_ylabel("area [m$^2$]")
    ax.set_title(f"{result.scenario.net.material.name} net, {result.scenario.bullets.speed:g} m/s, "
                 f"{result.scenario.bullets.shooting_angle:g} deg, {result.stats.engine}")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower center", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
