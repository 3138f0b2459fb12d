"""Work limits on a single run, so that no request can occupy a worker for ever.

The service may set tighter limits of its own; these bound what the library accepts at all.
"""

MAX_KNOTS_PER_SIDE = 41
"""Largest net: 41 x 41 knots (3,280 cables) [-]."""

MAX_SEGMENTS_PER_CABLE = 8
"""Finest mass-spring refinement [-]."""

MAX_NET_SIDE = 200.0
"""Largest designed side length (N - 1) l0 [m]."""

MAX_T_END = 60.0
"""Longest simulated time [s]."""

MIN_TIME_STEP = 1e-9
"""Shortest integration step [s]: 1000 times below the finest step any engine or contact has needed (1e-6 s);
below ~1e-300 s the run's bookkeeping divided by it overflowed (a run failed as an internal error)."""

MIN_OUTPUT_INTERVAL = 1e-6
"""Shortest spacing of the stored time series [s]."""

MAX_STEPS = 5_000_000
"""Most integration steps t_end / time_step [-]."""

MAX_CORE_SECONDS = 600.0
"""Most estimated work of one run up to ``t_end``, in core-seconds of the engine's measured cost per
node-step (``Scenario.work()``) [s]."""

MAX_SNAPSHOTS = 500
"""Most stored snapshots of all node positions [-]."""
