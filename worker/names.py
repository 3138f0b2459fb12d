"""Task names: the only part of ``worker`` that the API imports (it sends tasks by name)."""

RUN_SIMULATION = "tethernet.run_simulation"
"""Run one ``simulations`` row; the single argument is its id."""
