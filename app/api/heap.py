"""The served API process's heap, settled once it has started: its collector then pauses for milliseconds, not
for the tenth of a second a full collection of the start-up heap takes.

An API process starts with about 200,000 objects (FastAPI, pydantic's schemas, SQLAlchemy, the simulation's
models) that live as long as it does. Python's collector runs its full collection once enough objects have
outlived two young collections, and requests in flight when a young collection runs are such objects: under a
paced load of 850 GETs/s on PostgreSQL + Redis (2 API processes) each process ran a full collection every 3 to
4 s, each 80 to 125 ms, and every request that arrived meanwhile waited: the p99 latency was 98-172 ms at a p50
of 8-10 ms. Measured (``bench/api_load.py``'s h2load windows, 3 of 6 s each; seventeenth session):

- the start-up heap frozen (``gc.freeze()``, after a collection): no pause above 2.6 ms, p99 17-36 ms;
- young collections every 10,000 allocations instead of 700 (fewer objects in flight outlive them): no pause
  above 2 ms in the 18 s, p99 16-22 ms, but the full collections, rarer, still walk the whole heap;
- both: p99 15-19 ms, the API's CPU per GET the same within the noise (0.83-1.00 ms in all four runs).

Both it is, at start-up (before the first request: the figures above froze after 8 s of requests). Against the
code before, at fixed rates (three rounds of 5 s windows, both installations alternating, the machine busier):
p99 20-22 ms against 144-338 ms at 850 GETs/s; at 1,300/s it followed in every round (p99 39-83 ms), the code
before in one of three (268-587 ms). ``bench/api_load.py`` (``small``, h2load, PostgreSQL + Redis) against the
commit before, in one command each, five runs: the p99 at half rate 10-36 ms for GET and 12-25 ms for POST,
against 90-173 and 12-97 ms; the sustained rates are in its docstring (seventeenth session), as noisy as the
shared machine.

Only the served process does this (``create_app(served=True)``, which ``tethernet serve`` runs): a frozen
object's cycles are never collected, so a process that makes and drops apps (the tests) must not.
"""

from __future__ import annotations

import gc

YOUNG_COLLECTION_THRESHOLD = 10_000
"""Allocations of container objects, net of deallocations, between two young collections [-] (Python's default
is 700)."""


def settle() -> None:
    """Collect what start-up left, freeze the rest (the collector no longer walks it) and space the young
    collections out."""
    gc.collect()
    gc.freeze()
    _, older, oldest = gc.get_threshold()
    gc.set_threshold(YOUNG_COLLECTION_THRESHOLD, older, oldest)
