"""The OpenAPI document checked against the running app by a schema-driven fuzzer (schemathesis), on the
embedded default (SQLite files, keys required, one worker whose runs are cut at 5 s): zero 5xx, zero
responses that break their documented status, content type, headers or schema, on every operation.

The report (operations covered, test cases run, failures, requests the API answered) is printed and
written to ``artifacts/schemathesis/`` (summary.json, schemathesis' JSON and JUnit reports). The coverage
phase's deterministic cases (every boundary, type, missing field and method of every operation: about 6,000
test cases, most of the run) are not bounded; the random ones of the fuzzing and stateful phases are, by
``FUZZ_EXAMPLES`` per operation (about two minutes in all on two busy cores); ``TETHERNET_FUZZ_EXAMPLES``
raises it. The defects this test has found (a missing ``Allow`` header on 405 answers, a key's ``admin``
flag accepting non-booleans) are found by the coverage phase, whatever ``FUZZ_EXAMPLES``.

Two of schemathesis' checks are left out, for reasons of the API's design, not of its correctness:
- ``positive_data_acceptance`` (a request valid by the schema must be accepted): the scenario's rules that
  tie fields together (the net's side under 200 m, the step's stability, the output interval at least the
  step, a campaign's paths naming scenario fields) cannot be written in JSON Schema; such requests are
  422 naming the field, which is what the API promises.
- ``use_after_free`` (a DELETEd resource must be gone): ``DELETE /v1/simulations/{id}`` and
  ``DELETE /v1/campaigns/{id}`` cancel, and a cancelled run stays readable with its status.
"""

from __future__ import annotations

import json
import os
import re
import secrets
import subprocess
import sys
from pathlib import Path

import pytest

from tests.service.stack import ROOT, Stack, wait_until

pytestmark = [pytest.mark.integration, pytest.mark.timeout(900)]

FUZZ_EXAMPLES = int(os.environ.get("TETHERNET_FUZZ_EXAMPLES", "20"))
"""Random test cases per operation in the fuzzing phase, and the stateful phase's scenarios. 80 (about 8,400 cases
and 130 scenarios at seed 20261215) took twice as long as 20 (about 7,000 and 25), for cases of the kinds the
coverage phase sends systematically; both defects above still fail the run at 20 (checked by undoing each fix)."""
ARTIFACTS = ROOT / "artifacts" / "schemathesis"
EXCLUDED_CHECKS = "positive_data_acceptance,use_after_free"
ACCESS_LINE = re.compile(r'"[A-Z]+ [^"]* HTTP/1\.1" (\d{3})')


def test_the_fuzzer_finds_no_5xx_and_no_schema_violation(tmp_path, capsys):
    stack = Stack(tmp_path)
    # As a shared service runs: keys required, the fuzzer holding an admin key (so /v1/keys is fuzzed too, and
    # schemathesis checks that a request without the key is refused).
    key = "tn_fuzz_" + secrets.token_hex(16)
    # A live worker, as deployed: without one, health rightly answers 503 once fuzzed jobs are queued. Its
    # runs are cut at 5 s each, so that the fuzzer's valid scenarios cost little.
    stack.env.update(TETHERNET_AUTH="required", TETHERNET_ADMIN_KEY=key, TETHERNET_TASK_SOFT_TIME_LIMIT="5",
                     TETHERNET_TASK_TIME_LIMIT="10")
    try:
        stack.cli("db", "upgrade")
        stack._start("api", "serve", "--host", "127.0.0.1", "--port", str(stack.port), "--log-level", "info")
        wait_until(stack._healthy, timeout=60, what="the API's /v1/health")
        stack.start_worker("w1")
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        for old in ARTIFACTS.glob("*"):
            old.unlink()
        command = [
            str(Path(sys.executable).parent / "schemathesis"), "run", f"{stack.base_url}/openapi.json",
            "--checks", "all", "--exclude-checks", EXCLUDED_CHECKS, "--header", f"Authorization: Bearer {key}",
            "--phases", "examples,coverage,fuzzing,stateful",
            "--max-examples", str(FUZZ_EXAMPLES), "--seed", "20261215", "--workers", "1",
            "--report", "json,junit", "--report-dir", str(ARTIFACTS), "--no-color",
        ]
        run = subprocess.run(command, capture_output=True, text=True, timeout=800, cwd=tmp_path)
        (ARTIFACTS / "output.txt").write_text(run.stdout + run.stderr)
    finally:
        stack.close()

    report = json.loads(next(ARTIFACTS.glob("json-*.json")).read_text())
    statuses = [int(code) for code in ACCESS_LINE.findall(stack.log("api"))]
    summary = {
        "operations": report["operations"],
        "test_cases": report["test_cases"],
        "failures": report["failures"],
        "errors": report["errors"],
        "requests": len(statuses),
        "responses_5xx": sum(status >= 500 for status in statuses),
        "excluded_checks": EXCLUDED_CHECKS.split(","),
        "max_examples": FUZZ_EXAMPLES,
        "running_time_s": round(report["running_time"], 1),
    }
    (ARTIFACTS / "summary.json").write_text(json.dumps(summary, indent=2))
    with capsys.disabled():  # in the test run's output, not only in the artifacts
        print("\nschemathesis report:", json.dumps(summary, indent=2))

    tail = (run.stdout + run.stderr)[-4000:]
    assert report["operations"]["tested"] == report["operations"]["total"] >= 14, tail
    assert report["test_cases"]["generated"] > 100, tail
    assert report["failures"] == [] and report["errors"] == [], tail
    assert summary["requests"] >= report["test_cases"]["generated"] and summary["responses_5xx"] == 0
    assert run.returncode == 0, tail
