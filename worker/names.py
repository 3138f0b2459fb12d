"""Task names: the only part of ``worker`` that the API imports (it sends tasks by name)."""

RUN_SIMULATION = "tethernet.run_simulation"
"""Run one ``simulations`` row; the single argument is its id."""

RUN_CAMPAIGN_CHUNK = "tethernet.run_campaign_chunk"
"""Run several member rows of one campaign in order; arguments: the campaign id and a list of simulation ids."""
