"""The load of bench/api_load.py, run by locust in a process of its own (``locust -f ... --headless``): gevent
patches the process it runs in, which the other benchmarks must not share.

Offered rate, open-loop in shape: many users, each pacing itself at ``USER_RATE`` requests per second
(``constant_throughput``), their number stepped by :class:`Steps`. A user whose answer takes longer than its
pacing interval falls behind, so the achieved rate stops following the offered one once the server saturates
(which is what the benchmark looks for). Every response time is recorded by a request listener into the
window (step) it was sent in; at the end the windows (requests sent, latencies, errors) are written as JSON to
``$TETHERNET_LOAD_OUT``.

Settings from the environment: ``TETHERNET_LOAD_KIND`` (post or get), ``TETHERNET_LOAD_TARGET`` (the id a
GET reads), ``TETHERNET_LOAD_RATES`` (comma-separated offered rates [1/s], one window each),
``TETHERNET_LOAD_WINDOW`` (seconds per window; the first ``WARMUP`` s of each are not counted),
``TETHERNET_LOAD_KEY`` (an API key sent with every request, ``Authorization: Bearer``; none when empty).
"""

from __future__ import annotations

import gc
import json
import math
import os
import time
from pathlib import Path

from locust import LoadTestShape, constant_throughput, events, task
from locust.contrib.fasthttp import FastHttpUser

# The generator's own garbage collections paused all of its users at once, and their pauses were counted as
# the API's latency (and capped the rate it could offer): with them off here, one command against 9bf5631 on the
# embedded default, the GET of one run was sustained at 1,626 instead of 1,053 requests/s, its p99 at half rate
# 19 instead of 147 ms on the older API (bench/api_load.py's docstring). A run lasts a minute at most; what
# reference cycles it leaves are freed when it exits.
gc.disable()

USER_RATE = float(os.environ.get("TETHERNET_LOAD_USER_RATE", "5.0"))
"""Requests per second of one user [1/s] (bench/api_load.py's ``USER_RATE``, which h2load's clients share): a
200 ms pacing interval, well above the latency aimed at."""
WARMUP = float(os.environ.get("TETHERNET_LOAD_WARMUP", "0.7"))
"""Seconds at the start of each window that are not counted (users being added) [s]."""
ADAPTIVE = os.environ.get("TETHERNET_LOAD_ADAPTIVE", "0") == "1"
"""Stop after the first window whose sent rate fell below FOLLOW of the offered one, or that had errors."""
FOLLOW = 0.9

KIND = os.environ.get("TETHERNET_LOAD_KIND", "get")
TARGET = os.environ.get("TETHERNET_LOAD_TARGET", "")
RATES = [float(r) for r in os.environ.get("TETHERNET_LOAD_RATES", "50").split(",")]
WINDOW = float(os.environ.get("TETHERNET_LOAD_WINDOW", "4"))
OUT = os.environ.get("TETHERNET_LOAD_OUT", "load.json")
KEY = os.environ.get("TETHERNET_LOAD_KEY", "")
AUTHORIZATION = {"Authorization": f"Bearer {KEY}"} if KEY else {}
SCENARIO = Path(__file__).resolve().parents[1] / "examples" / "paper-baseline.json"
BODY = SCENARIO.read_bytes()

_windows = [{"rate": r, "sent": 0, "latencies_ms": [], "errors": 0, "errors_sample": []} for r in RATES]
_start: list[float] = []


def _window_of(now: float) -> int | None:
    if not _start:
        return None
    elapsed = now - _start[0]
    index = int(elapsed // WINDOW)
    if index >= len(_windows) or elapsed - index * WINDOW < WARMUP:
        return None
    return index


@events.test_start.add_listener
def _started(**_kwargs):
    _start.append(time.monotonic())


@events.request.add_listener
def _record(response_time, exception, start_time=None, response=None, **_kwargs):
    sent = time.monotonic() - response_time / 1e3
    index = _window_of(sent)
    if index is None:
        return
    window = _windows[index]
    if exception is not None:
        window["errors"] += 1
        if len(window["errors_sample"]) < 3:
            window["errors_sample"].append(repr(exception)[:200])
    else:
        window["latencies_ms"].append(response_time)


@events.quitting.add_listener
def _write(**_kwargs):
    """The windows with their latencies; bench/api_load.py takes their figures (``_figures``)."""
    Path(OUT).write_text(json.dumps(_windows))


class Steps(LoadTestShape):
    """One window per offered rate: ``rate / USER_RATE`` users, added within half a second."""

    def tick(self):
        elapsed = self.get_run_time()
        index = int(elapsed // WINDOW)
        if index >= len(RATES):
            return None
        if ADAPTIVE and index > 1:  # window 0 warms the server up (connections, first imports)
            previous = _windows[index - 1]
            if previous["errors"] or previous["sent"] < FOLLOW * previous["rate"] * (WINDOW - WARMUP):
                return None
        users = max(1, math.ceil(RATES[index] / USER_RATE))
        return users, max(users * 2.0, 1.0)


class ApiUser(FastHttpUser):
    wait_time = constant_throughput(USER_RATE)
    connection_timeout = 10.0
    network_timeout = 10.0

    @task
    def one(self):
        index = _window_of(time.monotonic())
        if index is not None:
            _windows[index]["sent"] += 1
        if KIND == "post":
            self.client.post("/v1/simulations", data=BODY, name="POST /v1/simulations",
                             headers={"Content-Type": "application/json", **AUTHORIZATION})
        else:
            self.client.get(f"/v1/simulations/{TARGET}", headers=AUTHORIZATION, name="GET /v1/simulations/{id}")
