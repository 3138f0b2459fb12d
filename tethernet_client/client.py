"""``Client`` (sync) and ``AsyncClient``: the same operations, over httpx. Each sends the
:mod:`tethernet_client._calls` of an operation; only waiting and paging differ in how they sleep."""

from __future__ import annotations

import asyncio
import time
from collections.abc import Awaitable, Callable, Sequence
from typing import Any

import httpx

from app.api import schemas
from tethernet_client import _calls as calls
from tethernet_client._calls import CAMPAIGN_FINISHED, SIMULATION_FINISHED, Call, Series

DEFAULT_TIMEOUT = 60.0
"""Seconds for one HTTP request (not for a wait)."""

Progress = Callable[[Any], Any]
"""Called with each status read while waiting (a SimulationDetail or a CampaignStatus)."""


def _headers(api_key: str | None) -> dict[str, str]:
    headers = {"Accept": "application/json", "User-Agent": "tethernet-client"}
    if api_key:
        headers["Authorization"] = f"Bearer {api_key}"
    return headers


def _deadline(timeout: float | None) -> float:
    return float("inf") if timeout is None else time.monotonic() + timeout


def _timed_out(what: str, timeout: float | None, last: Any) -> TimeoutError:
    return TimeoutError(f"{what} did not finish within {timeout:g} s (last status: {getattr(last, 'status', '?')})")


class _Operations:
    """The operations, each a call to ``self._send`` (blocking or awaitable)."""

    def _send(self, call: Call) -> Any:  # pragma: no cover - defined by each client
        raise NotImplementedError

    # simulations
    def submit(self, scenario: Any, idempotency_key: str | None = None):
        """Queue a scenario (a dict, or a ``sim.Scenario``); ``Submitted`` (id, status, location)."""
        return self._send(calls.submit(scenario, idempotency_key))

    def simulation(self, simulation_id: str):
        """``SimulationDetail``: status, progress, scenario, metrics once succeeded."""
        return self._send(calls.simulation(simulation_id))

    def simulations(self, **filters: Any):
        """``SimulationPage`` of the list endpoint's filters (``material="kevlar"``, ``max_area_min=95``,
        ``sort="-max_area"``, ``campaign_id=...``, ``include_members=True``, ``captured=True``,
        ``capture_outcome_confirmed=False``, ``limit``, ``offset``)."""
        return self._send(calls.simulations(filters))

    def cancel(self, simulation_id: str):
        return self._send(calls.cancel(simulation_id))

    def purge(self, simulation_id: str):
        """Remove a finished simulation and its outputs."""
        return self._send(calls.purge(simulation_id))

    def timeseries(self, simulation_id: str):
        """``Series``: every output column as a numpy array, with units."""
        return self._send(calls.timeseries(simulation_id))

    def snapshots(self, simulation_id: str):
        return self._send(calls.snapshots(simulation_id))

    # campaigns
    def submit_campaign(self, spec: Any, idempotency_key: str | None = None):
        """Queue a campaign ``{name, base, design}``; ``CampaignSubmitted`` (id, members)."""
        return self._send(calls.submit_campaign(spec, idempotency_key))

    def campaign(self, campaign_id: str):
        return self._send(calls.campaign(campaign_id))

    def campaigns(self, **filters: Any):
        return self._send(calls.campaigns(filters))

    def cancel_campaign(self, campaign_id: str):
        return self._send(calls.cancel_campaign(campaign_id))

    def purge_campaign(self, campaign_id: str):
        """Remove a finished campaign with its members and their outputs."""
        return self._send(calls.purge_campaign(campaign_id))

    def campaign_results(self, campaign_id: str, status: str | None = None):
        """The results table (one row per member) as a ``pyarrow.Table``."""
        return self._send(calls.campaign_results(campaign_id, status))

    def campaign_results_csv(self, campaign_id: str, status: str | None = None):
        return self._send(calls.campaign_results_csv(campaign_id, status))

    def sensitivity(self, campaign_id: str):
        """``{method, complete, members_succeeded, items}``."""
        return self._send(calls.sensitivity(campaign_id))

    def sensitivity_csv(self, campaign_id: str):
        return self._send(calls.sensitivity_csv(campaign_id))

    def campaign_capture(self, campaign_id: str):
        """``{campaign_id, complete, items}``: capture probability per group with its 95 % Wilson interval."""
        return self._send(calls.campaign_capture(campaign_id))

    # keys (admin keys) and health
    def create_key(self, team: str, admin: bool = False, note: str | None = None):
        return self._send(calls.create_key(team, admin, note))

    def keys(self, include_revoked: bool = False):
        return self._send(calls.keys(include_revoked))

    def revoke_key(self, key_id: str):
        return self._send(calls.revoke_key(key_id))

    def health(self):
        return self._send(calls.health())


class Client(_Operations):
    """A blocking client::

        with Client("http://127.0.0.1:8000", api_key=KEY) as tn:
            run = tn.wait(tn.submit({"bullets": {"speed": 12}}).id)
            tn.metrics(run.id)["max_area"], tn.timeseries(run.id)["area"]

    ``http`` may be an ``httpx.Client`` of one's own (its ``base_url`` is used; e.g. FastAPI's TestClient).
    A call the service answers 503 (unavailable: nothing done) is sent again after each of ``resend_delays``
    seconds (``RESEND_DELAYS``; ``()``: never) if that is safe: reads, deletions, and submissions, which
    carry an ``Idempotency-Key`` (a new one unless given).
    """

    def __init__(self, base_url: str = "http://127.0.0.1:8000", api_key: str | None = None,
                 timeout: float = DEFAULT_TIMEOUT, http: httpx.Client | None = None,
                 resend_delays: Sequence[float] = calls.RESEND_DELAYS):
        self._owned = http is None
        self._http = http if http is not None else httpx.Client(base_url=base_url.rstrip("/"), timeout=timeout)
        self._headers = _headers(api_key)
        self._resend_delays = tuple(resend_delays)

    def _send(self, call: Call) -> Any:
        for delay in (*self._resend_delays, None):
            response = self._http.request(call.method, call.path, params=call.params, json=call.json,
                                          headers={**self._headers, **call.headers})
            if delay is None or not calls.should_resend(call, response):
                break
            time.sleep(delay)
        return call.parse(calls.checked(response, call.any_status))

    def metrics(self, simulation_id: str) -> dict[str, Any]:
        """The metrics of a succeeded run (``NotSucceeded`` otherwise)."""
        return calls.metrics_of(self.simulation(simulation_id))

    def wait(self, simulation_id: str, timeout: float | None = None, interval: float = 0.5,
             progress: Progress | None = None) -> schemas.SimulationDetail:
        """Poll until the run has finished (succeeded, failed or cancelled); ``progress(detail)`` each time;
        ``TimeoutError`` after ``timeout`` seconds (None: no limit)."""
        return self._poll(lambda: self.simulation(simulation_id), SIMULATION_FINISHED,
                          f"simulation {simulation_id}", timeout, interval, progress)

    def wait_campaign(self, campaign_id: str, timeout: float | None = None, interval: float = 1.0,
                      progress: Progress | None = None) -> schemas.CampaignStatus:
        """Poll until the campaign has finished; ``progress(status)`` each time."""
        return self._poll(lambda: self.campaign(campaign_id), CAMPAIGN_FINISHED,
                          f"campaign {campaign_id}", timeout, interval, progress)

    def _poll(self, read, finished, what, timeout, interval, progress):
        deadline = _deadline(timeout)
        while True:
            state = read()
            if progress is not None:
                progress(state)
            if state.status in finished:
                return state
            if time.monotonic() + interval > deadline:
                raise _timed_out(what, timeout, state)
            time.sleep(interval)

    def campaign_rows(self, campaign_id: str, status: str | None = None) -> list[dict[str, Any]]:
        """Every results row as a dict (JSON pages followed to the end)."""
        rows: list[dict[str, Any]] = []
        call = calls.campaign_rows_page(f"/v1/campaigns/{campaign_id}/results",
                                        calls._params({"format": "json", "status": status}))
        while True:
            page = self._send(call)
            rows.extend(page["items"])
            if not page.get("next"):
                return rows
            call = calls.campaign_rows_page(page["next"], None)

    def close(self) -> None:
        if self._owned:
            self._http.close()

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class AsyncClient(_Operations):
    """The same operations, awaitable::

        async with AsyncClient(url, api_key=KEY) as tn:
            run = await tn.wait((await tn.submit({})).id)
    """

    def __init__(self, base_url: str = "http://127.0.0.1:8000", api_key: str | None = None,
                 timeout: float = DEFAULT_TIMEOUT, http: httpx.AsyncClient | None = None,
                 resend_delays: Sequence[float] = calls.RESEND_DELAYS):
        self._owned = http is None
        self._http = http if http is not None else httpx.AsyncClient(base_url=base_url.rstrip("/"), timeout=timeout)
        self._headers = _headers(api_key)
        self._resend_delays = tuple(resend_delays)

    async def _send(self, call: Call) -> Any:
        for delay in (*self._resend_delays, None):
            response = await self._http.request(call.method, call.path, params=call.params, json=call.json,
                                                headers={**self._headers, **call.headers})
            if delay is None or not calls.should_resend(call, response):
                break
            await asyncio.sleep(delay)
        return call.parse(calls.checked(response, call.any_status))

    async def metrics(self, simulation_id: str) -> dict[str, Any]:
        return calls.metrics_of(await self.simulation(simulation_id))

    async def wait(self, simulation_id: str, timeout: float | None = None, interval: float = 0.5,
                   progress: Progress | None = None) -> schemas.SimulationDetail:
        """As ``Client.wait``; ``progress`` may be a coroutine function."""
        return await self._poll(lambda: self.simulation(simulation_id), SIMULATION_FINISHED,
                                f"simulation {simulation_id}", timeout, interval, progress)

    async def wait_campaign(self, campaign_id: str, timeout: float | None = None, interval: float = 1.0,
                            progress: Progress | None = None) -> schemas.CampaignStatus:
        return await self._poll(lambda: self.campaign(campaign_id), CAMPAIGN_FINISHED,
                                f"campaign {campaign_id}", timeout, interval, progress)

    async def _poll(self, read, finished, what, timeout, interval, progress):
        deadline = _deadline(timeout)
        while True:
            state = await read()
            await _report(progress, state)
            if state.status in finished:
                return state
            if time.monotonic() + interval > deadline:
                raise _timed_out(what, timeout, state)
            await asyncio.sleep(interval)

    async def campaign_rows(self, campaign_id: str, status: str | None = None) -> list[dict[str, Any]]:
        rows: list[dict[str, Any]] = []
        call = calls.campaign_rows_page(f"/v1/campaigns/{campaign_id}/results",
                                        calls._params({"format": "json", "status": status}))
        while True:
            page = await self._send(call)
            rows.extend(page["items"])
            if not page.get("next"):
                return rows
            call = calls.campaign_rows_page(page["next"], None)

    async def aclose(self) -> None:
        if self._owned:
            await self._http.aclose()

    async def __aenter__(self) -> AsyncClient:
        return self

    async def __aexit__(self, *exc) -> None:
        await self.aclose()


async def _report(progress: Progress | None, status: Any) -> None:
    """Call ``progress`` (a function or a coroutine function) with a status."""
    if progress is not None:
        answer = progress(status)
        if isinstance(answer, Awaitable):
            await answer


__all__ = ["AsyncClient", "Client", "Series"]
