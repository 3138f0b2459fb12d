"""The client sends a call again when the service answers 503 and that is safe (tethernet_client.Call.resendable):
a script polling a long campaign used to stop at the one 503 the API answers on a database connection the
database had dropped (tests/service/test_faults.py shows that answer, and the client getting past it). The
service is replaced here by an httpx transport that answers 503 a given number of times."""

from __future__ import annotations

import httpx
import pytest

from tests.conftest import run_coroutine
from tethernet_client import ApiError, AsyncClient, Client
from tethernet_client import _calls as calls


class Flaky:
    """Answers 503 to the first ``failures`` requests, then ``answer``; keeps what it was sent."""

    def __init__(self, failures: int, answer: dict, status: int = 200):
        self.failures, self.answer, self.status = failures, answer, status
        self.requests: list[httpx.Request] = []

    def __call__(self, request: httpx.Request) -> httpx.Response:
        self.requests.append(request)
        if len(self.requests) <= self.failures:
            return httpx.Response(503, json={"title": "database unavailable", "status": 503})
        return httpx.Response(self.status, json=self.answer)


def _client(service: Flaky, delays=(0.0, 0.0, 0.0)) -> Client:
    return Client(http=httpx.Client(base_url="http://test", transport=httpx.MockTransport(service)),
                  resend_delays=delays)


def test_a_read_is_sent_again_after_a_503():
    service = Flaky(2, {"status": "ok"})
    assert _client(service)._send(calls.campaign_capture("c1")) == {"status": "ok"}
    assert len(service.requests) == 3


def test_a_submission_is_sent_again_with_the_same_idempotency_key():
    service = Flaky(1, {"id": "s1", "status": "queued", "location": "/v1/simulations/s1"}, status=202)
    submitted = _client(service).submit({})
    assert submitted.id == "s1" and len(service.requests) == 2
    keys = {request.headers["Idempotency-Key"] for request in service.requests}
    assert len(keys) == 1 and keys != {""}
    # Each submission has a key of its own unless given one.
    other = Flaky(0, {"id": "s2", "status": "queued", "location": "/v1/simulations/s2"}, status=202)
    client = _client(other)
    client.submit({})
    client.submit({}, idempotency_key="mine")
    first, second = (request.headers["Idempotency-Key"] for request in other.requests)
    assert first not in keys and second == "mine"


def test_a_post_without_a_key_and_health_are_not_sent_again():
    service = Flaky(1, {"ok": True})
    with pytest.raises(ApiError) as raised:
        _client(service)._send(calls.Call("POST", "/v1/keys", lambda r: r.json(), json={"team": "t"}))
    assert raised.value.status == 503 and len(service.requests) == 1
    health = Flaky(5, {"ok": True})
    assert _client(health).health()["status"] == 503 and len(health.requests) == 1


def test_the_503_is_raised_after_the_last_resend():
    service = Flaky(10, {"status": "ok"})
    with pytest.raises(ApiError) as raised:
        _client(service, delays=(0.0, 0.0)).campaign_capture("c1")
    assert raised.value.status == 503 and len(service.requests) == 3
    never = Flaky(10, {"status": "ok"})
    with pytest.raises(ApiError):
        _client(never, delays=()).campaign_capture("c1")
    assert len(never.requests) == 1


def test_the_async_client_sends_a_read_again_too():
    service = Flaky(2, {"status": "ok"})

    async def read():
        transport = httpx.MockTransport(service)
        async with AsyncClient(http=httpx.AsyncClient(base_url="http://test", transport=transport),
                               resend_delays=(0.0, 0.0, 0.0)) as tn:
            return await tn.campaign_capture("c1")

    # In a thread of its own: the browser tests' Playwright may leave an event loop running here.
    assert run_coroutine(read()) == {"status": "ok"} and len(service.requests) == 3
