"""Task names, shared by the API (which sends tasks by name) and the workers (which register them), so that
neither imports the other."""

RUN_SIMULATION = "tethernet.run_simulation"
"""Run one ``simulations`` row; the single argument is its id."""

RUN_CAMPAIGN_CHUNK = "tethernet.run_campaign_chunk"
"""Run several member rows of one campaign in order; arguments: the campaign id and a list of simulation ids."""
