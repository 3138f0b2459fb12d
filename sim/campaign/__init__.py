"""Batch campaigns: designs (grid, one-at-a-time, Monte Carlo, Latin hypercube), their expansion into
members, sensitivity tables, and a local runner on all cores.

    >>> from sim.campaign import load_spec, run_local, sensitivity_table
    >>> spec = load_spec("examples/paper-study.json")
    >>> run = run_local(spec)
    >>> rows = sensitivity_table(spec, run.rows)

Nothing here imports web, SQL or queue code. The runners (``run_local``, ``run_members``) import the compiled
kernels on first use (:mod:`sim.lazy`).
"""

from sim.campaign.designs import (
    CampaignError,
    CampaignLimits,
    CampaignSpec,
    GridDesign,
    LatinHypercubeDesign,
    Member,
    MonteCarloDesign,
    OneAtATimeDesign,
    load_spec,
)
from sim.campaign.results import OUTPUT_COLUMNS, member_row, outcome_of, results_row, run_member, to_csv, write_csv
from sim.campaign.sensitivity import (
    one_at_a_time_sensitivity,
    sampled_sensitivity,
    sensitivity_table,
)
from sim.lazy import lazy_exports

__all__ = [
    "OUTPUT_COLUMNS",
    "CampaignError",
    "CampaignLimits",
    "CampaignRun",
    "CampaignSpec",
    "GridDesign",
    "LatinHypercubeDesign",
    "Member",
    "MonteCarloDesign",
    "OneAtATimeDesign",
    "chunk_size",
    "load_spec",
    "member_row",
    "one_at_a_time_sensitivity",
    "outcome_of",
    "results_row",
    "run_local",
    "run_member",
    "run_members",
    "sampled_sensitivity",
    "sensitivity_table",
    "to_csv",
    "write_csv",
]

__getattr__, __dir__ = lazy_exports(globals(), {
    "chunk_size": "sim.campaign.execution",
    "run_members": "sim.campaign.execution",
    "CampaignRun": "sim.campaign.local",
    "run_local": "sim.campaign.local",
})
