"""The requests of the client and how their answers are read, without I/O: each operation is a
:class:`Call`, sent by the sync or the async client (:mod:`tethernet_client.client`)."""

from __future__ import annotations

import io
import uuid
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import httpx
from pydantic import BaseModel

from app.api import schemas

SIMULATION_FINISHED = frozenset({"succeeded", "failed", "cancelled"})
CAMPAIGN_FINISHED = frozenset({"succeeded", "completed", "failed", "cancelled"})


class ApiError(RuntimeError):
    """A non-2xx answer: ``status``, the problem+json document (``problem``) and its ``field``, if any."""

    def __init__(self, status: int, problem: dict[str, Any] | None, text: str, method: str, url: str):
        self.status = status
        self.problem = problem or {}
        self.field = self.problem.get("field")
        detail = self.problem.get("detail") or self.problem.get("title") or text[:500] or f"HTTP {status}"
        errors = self.problem.get("errors") or []
        if len(errors) > 1:
            detail += "; " + "; ".join(f"{e.get('field', '?')}: {e.get('message', '')}" for e in errors[1:])
        super().__init__(f"{method} {url}: HTTP {status}: {detail}")


class NotSucceeded(RuntimeError):
    """Outputs asked of a simulation that did not succeed (``simulation`` holds it, with its error)."""

    def __init__(self, simulation: schemas.SimulationDetail):
        self.simulation = simulation
        error = simulation.error.message if simulation.error else ""
        super().__init__(f"simulation {simulation.id} is {simulation.status}" + (f": {error}" if error else ""))


@dataclass(frozen=True)
class Series:
    """A run's time series: ``columns[name]`` is a numpy array (a list if numpy is not installed),
    ``units[name]`` its SI unit; ``series["area"]`` is ``series.columns["area"]``."""

    simulation_id: str
    frame: str
    units: dict[str, str]
    columns: dict[str, Any]

    def __getitem__(self, name: str):
        return self.columns[name]

    def __contains__(self, name: str) -> bool:
        return name in self.columns


@dataclass
class Call:
    method: str
    path: str
    parse: Callable[[httpx.Response], Any]
    params: dict[str, Any] | None = None
    json: Any = None
    headers: dict[str, str] = field(default_factory=dict)
    any_status: bool = False
    """Parse the answer whatever its status (health answers 503 with its body)."""

    @property
    def resendable(self) -> bool:
        """Whether a 503 may be answered by sending the call again: a read or a deletion, or a submission with an
        ``Idempotency-Key`` (the service answers a repeat with the first answer); never health, whose 503 is
        its answer."""
        if self.any_status:
            return False
        return self.method in ("GET", "DELETE") or "Idempotency-Key" in self.headers


RESEND_DELAYS = (0.5, 1.0, 2.0)
"""Waits [s] before each resend of a call the service answered 503: its database or broker was away for the
request (a restart, a failover, or a pooled connection the database had dropped: the first request on it
fails, the next reconnects), so nothing was done. A script polling a long campaign then goes on instead of
stopping at the first such answer; after the last resend the 503 is raised (``ApiError``)."""


def should_resend(call: Call, response: httpx.Response) -> bool:
    return response.status_code == 503 and call.resendable


def checked(response: httpx.Response, any_status: bool = False) -> httpx.Response:
    if response.is_success or any_status:
        return response
    try:
        problem = response.json()
        problem = problem if isinstance(problem, dict) else None
    except ValueError:
        problem = None
    raise ApiError(response.status_code, problem, response.text, response.request.method, str(response.request.url))


def _model(model: type[BaseModel]) -> Callable[[httpx.Response], Any]:
    return lambda response: model.model_validate(response.json())


def _json(response: httpx.Response) -> Any:
    return response.json()


def _bytes(response: httpx.Response) -> bytes:
    return response.content


def _nothing(response: httpx.Response) -> None:
    return None


def _body(value: Any) -> Any:
    """A scenario or campaign as JSON: a dict as is, a pydantic model (``sim.Scenario``) dumped."""
    if isinstance(value, BaseModel):
        return value.model_dump(mode="json")
    return dict(value)


def _series(response: httpx.Response) -> Series:
    body = response.json()
    try:
        import numpy as np
    except ImportError:  # numpy is optional: plain lists then
        columns = dict(body["columns"])
    else:
        columns = {name: np.asarray(values, dtype=np.float64) for name, values in body["columns"].items()}
    return Series(simulation_id=body["simulation_id"], frame=body.get("frame", ""), units=body.get("units", {}),
                  columns=columns)


def _arrow(response: httpx.Response):
    import pyarrow.parquet as pq

    return pq.read_table(io.BytesIO(response.content))


def _params(filters: Mapping[str, Any]) -> dict[str, Any]:
    return {k: (str(v).lower() if isinstance(v, bool) else v) for k, v in filters.items() if v is not None}


# ---------------------------------------------------------------------------------------------- simulations


def _idempotent(key: str | None) -> dict[str, str]:
    """The ``Idempotency-Key`` header: the caller's, else a new one, so that the call can be sent again after a
    503 or a lost answer without queueing the work twice."""
    return {"Idempotency-Key": key or str(uuid.uuid4())}


def submit(scenario: Any, idempotency_key: str | None = None) -> Call:
    return Call("POST", "/v1/simulations", _model(schemas.Submitted), json=_body(scenario),
                headers=_idempotent(idempotency_key))


def simulation(simulation_id: str) -> Call:
    return Call("GET", f"/v1/simulations/{simulation_id}", _model(schemas.SimulationDetail))


def simulations(filters: Mapping[str, Any]) -> Call:
    return Call("GET", "/v1/simulations", _model(schemas.SimulationPage), params=_params(filters))


def cancel(simulation_id: str) -> Call:
    return Call("DELETE", f"/v1/simulations/{simulation_id}", _model(schemas.SimulationDetail))


def purge(simulation_id: str) -> Call:
    return Call("DELETE", f"/v1/simulations/{simulation_id}", _nothing, params={"purge": "true"})


def timeseries(simulation_id: str) -> Call:
    return Call("GET", f"/v1/simulations/{simulation_id}/timeseries", _series, params={"format": "json"})


def snapshots(simulation_id: str) -> Call:
    return Call("GET", f"/v1/simulations/{simulation_id}/snapshots", _json)


def metrics_of(detail: schemas.SimulationDetail) -> dict[str, Any]:
    if detail.status != "succeeded" or detail.metrics is None:
        raise NotSucceeded(detail)
    return detail.metrics


# ------------------------------------------------------------------------------------------------ campaigns


def submit_campaign(spec: Any, idempotency_key: str | None = None) -> Call:
    return Call("POST", "/v1/campaigns", _model(schemas.CampaignSubmitted), json=_body(spec),
                headers=_idempotent(idempotency_key))


def campaign(campaign_id: str) -> Call:
    return Call("GET", f"/v1/campaigns/{campaign_id}", _model(schemas.CampaignStatus))


def campaigns(filters: Mapping[str, Any]) -> Call:
    return Call("GET", "/v1/campaigns", _model(schemas.CampaignPage), params=_params(filters))


def cancel_campaign(campaign_id: str) -> Call:
    return Call("DELETE", f"/v1/campaigns/{campaign_id}", _model(schemas.CampaignStatus))


def purge_campaign(campaign_id: str) -> Call:
    return Call("DELETE", f"/v1/campaigns/{campaign_id}", _nothing, params={"purge": "true"})


def campaign_results(campaign_id: str, status: str | None = None) -> Call:
    return Call("GET", f"/v1/campaigns/{campaign_id}/results", _arrow,
                params=_params({"format": "parquet", "status": status}))


def campaign_results_csv(campaign_id: str, status: str | None = None) -> Call:
    return Call("GET", f"/v1/campaigns/{campaign_id}/results", _bytes,
                params=_params({"format": "csv", "status": status}))


def campaign_rows_page(path: str, params: dict[str, Any] | None) -> Call:
    return Call("GET", path, _json, params=params)


def sensitivity(campaign_id: str) -> Call:
    return Call("GET", f"/v1/campaigns/{campaign_id}/sensitivity", _json, params={"format": "json"})


def campaign_capture(campaign_id: str) -> Call:
    return Call("GET", f"/v1/campaigns/{campaign_id}/capture", _json)


def sensitivity_csv(campaign_id: str) -> Call:
    return Call("GET", f"/v1/campaigns/{campaign_id}/sensitivity", _bytes, params={"format": "csv"})


# ------------------------------------------------------------------------------------------ keys and health


def create_key(team: str, admin: bool = False, note: str | None = None) -> Call:
    body = schemas.KeyRequest(team=team, admin=admin, note=note).model_dump()
    return Call("POST", "/v1/keys", _model(schemas.KeyCreated), json=body)


def keys(include_revoked: bool = False) -> Call:
    return Call("GET", "/v1/keys", lambda r: schemas.KeyPage.model_validate(r.json()).items,
                params=_params({"include_revoked": include_revoked}))


def revoke_key(key_id: str) -> Call:
    return Call("DELETE", f"/v1/keys/{key_id}", _model(schemas.KeyInfo))


def health() -> Call:
    return Call("GET", "/v1/health", _json, any_status=True)
