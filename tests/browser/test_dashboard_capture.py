"""The dashboard of capture runs, in headless Chromium against the real API and worker: the target body in
the 3D replay (its shape drawn, its position and attitude at each snapshot those of the stored time series,
in WebGL and in the 2D fallback), the contact timeline (as many points as the API's series, its peak the run's
peak contact force), the capture outcome cards, the stored runs list's capture column and filters, and the
capture probability per group on the campaign page (the endpoint's numbers)."""

from __future__ import annotations

import re

import numpy as np
import pytest

from tests.browser.canvas import hex_rgb, pixels
from tests.browser.test_dashboard import NO_WEBGL, wait_campaign
from tests.service.test_capture_api import STUDY

pytestmark = [pytest.mark.browser, pytest.mark.integration, pytest.mark.timeout(240)]

TUMBLING_CYLINDER = {
    "net": {"knots_per_side": 5},
    "approach": {"target_distance": 3.0},
    "target": {"shape": "cylinder", "radius": 0.5, "length": 1.0, "mass": 200.0,
               "euler_angles": [0.0, 90.0, 0.0], "angular_velocity": [0.0, 1.0, 2.0]},
    "numerics": {"t_end": 1.0, "snapshot_count": 12},
}
"""A 5 x 5 net meeting a tumbling cylinder 3 m away at 0.33 s (a few seconds of work)."""

BODY = hex_rgb("#f472b6")


def _quaternion_at(columns: dict, t: float) -> np.ndarray:
    i = int(np.argmin(np.abs(np.asarray(columns["time"]) - t)))
    return np.array([columns[f"target_q{a}"][i] for a in "wxyz"]), np.array(
        [columns[f"target_{a}"][i] for a in "xyz"])


def _shown_state(page) -> tuple[np.ndarray, np.ndarray, float]:
    view = page.locator("#net3d")
    q = np.array([float(v) for v in view.get_attribute("data-target-quaternion").split(",")])
    p = np.array([float(v) for v in view.get_attribute("data-target-position").split(",")])
    return q, p, float(view.get_attribute("data-time"))


def _go_to_frame(page, value: str, frame: str) -> None:
    page.eval_on_selector("#scrub", f"s => {{ s.value = '{value}'; s.dispatchEvent(new Event('input')); }}")
    page.wait_for_function(f"document.querySelector('#net3d').dataset.frame === '{frame}'")


def test_run_page_draws_the_target_and_the_contact_timeline(page, stack, artifacts):
    simulation_id = stack.submit(TUMBLING_CYLINDER)
    assert stack.wait_status(simulation_id, ("succeeded", "failed"))["status"] == "succeeded"
    body = stack.get(simulation_id)
    metrics = body["metrics"]
    assert metrics["first_contact_time"] is not None, "the case must touch the target"
    columns = stack.client.get(f"/v1/simulations/{simulation_id}/timeseries").json()["columns"]
    snapshots = stack.client.get(f"/v1/simulations/{simulation_id}/snapshots").json()

    page.goto(f"/dashboard/simulations/{simulation_id}")
    page.wait_for_selector("body[data-ready='true']", timeout=30_000)
    page.wait_for_function("document.querySelector('#net3d').dataset.rendered > 0")
    assert page.get_attribute("body", "data-draw-errors") is None
    view = page.locator("#net3d")
    assert view.get_attribute("data-renderer") == "webgl"
    assert view.get_attribute("data-target-shape") == "cylinder"

    # The body drawn at each end of the replay, where and as the time series say it is; the tumble shows.
    states = []
    for value, frame in (("0", "0"), ("1000", str(len(snapshots["time"]) - 1))):
        _go_to_frame(page, value, frame)
        page.wait_for_timeout(200)
        q, p, t = _shown_state(page)
        assert t == pytest.approx(snapshots["time"][int(frame)], abs=1e-4)
        stored_q, stored_p = _quaternion_at(columns, t)
        assert abs(float(q @ stored_q)) == pytest.approx(1.0, abs=1e-5), (q, stored_q)  # same rotation
        assert p == pytest.approx(stored_p, abs=1e-5)
        drawn = pixels(page, "#net3d canvas", {"body": BODY}, tolerance=30)
        assert drawn["counts"]["body"] > 300, drawn
        states.append((q, drawn["counts"]["body"]))
    assert abs(float(states[0][0] @ states[1][0])) < 0.9, "the cylinder tumbles between the first and last snapshot"
    page.locator("#net3d-panel").screenshot(path=str(artifacts / "12-run-capture-net3d.png"))

    # Contact timeline: every stored sample plotted, its peak the run's peak contact force, first contact marked.
    timeline = page.locator("#contact-plot .time-plot")
    assert page.locator("#contact-panel").is_visible()
    assert int(timeline.get_attribute("data-points")) == len(columns["time"]) == len(columns["contact_force"])
    assert float(timeline.get_attribute("data-peak-force")) == pytest.approx(metrics["peak_contact_force"], rel=1e-9)
    assert "first-contact" in timeline.get_attribute("data-marks").split()
    drawn = pixels(page, "#contact-plot canvas", {"force": hex_rgb("#db2777"), "points": hex_rgb("#4b5563")},
                   tolerance=20)
    assert drawn["counts"]["force"] > 30 and drawn["counts"]["points"] > 30, drawn
    outcome = page.eval_on_selector("#metrics [data-metric='capture_outcome'] .v", "v => v.firstChild.textContent")
    assert outcome == ("captured" if metrics["captured"] else metrics["capture_outcome"])
    confirmation = page.locator("#quality [data-flag='capture_outcome_confirmed']")
    assert confirmation.get_attribute("data-value") == str(metrics["capture_outcome_confirmed"] is True).lower()
    first = page.text_content("#metrics [data-metric='first_contact_time'] .v")
    assert first.startswith(f"{metrics['first_contact_time']:.4g}"), first
    # Each capture figure with its estimated error from the companion run (no limit: not in the claim).
    estimated = metrics["estimated_error"]
    for name in ("first_contact_time", "area_at_first_contact", "peak_contact_force", "contact_points_max",
                 "target_delta_v", "target_spin_final"):
        shown = page.locator(f"#metrics [data-estimated-error='{name}']").inner_text()
        assert float(re.search(r"([0-9.]+)\s*%", shown).group(1)) == pytest.approx(100 * estimated[name], abs=0.006)
    page.locator("#contact-panel").screenshot(path=str(artifacts / "13-run-contact-timeline.png"))

    # Without WebGL the 2D projection draws the same body.
    page.add_init_script(NO_WEBGL)
    page.reload()
    page.wait_for_selector("body[data-ready='true']", timeout=30_000)
    page.wait_for_function("document.querySelector('#net3d').dataset.rendered > 0")
    assert page.get_attribute("#net3d", "data-renderer") == "canvas2d"
    _go_to_frame(page, "0", "0")
    q, p, _ = _shown_state(page)
    assert abs(float(q @ states[0][0])) == pytest.approx(1.0, abs=1e-5)
    drawn = pixels(page, "#net3d canvas", {"body": BODY}, tolerance=30)
    assert drawn["counts"]["body"] > 300, drawn

    # The stored runs list: the capture column, and the capture filters the list endpoint applies in SQL.
    shown = "captured" if metrics["captured"] else metrics["capture_outcome"]
    other = next(o for o in ("passed", "bounced") if o != shown)
    assert metrics["capture_outcome_confirmed"] is not None, "the run's companion compared its outcome"
    confirmed = str(metrics["capture_outcome_confirmed"]).lower()
    opposite = "false" if confirmed == "true" else "true"
    page.goto(f"/dashboard/?capture_outcome={shown}&capture_outcome_confirmed={confirmed}")
    row = page.locator(f"#runs-table tr[data-id='{simulation_id}']")
    row.wait_for(timeout=30_000)
    expected = shown if metrics["capture_outcome_confirmed"] is not False else f"{shown} (unconfirmed)"
    assert row.locator("td[data-key='capture']").inner_text().strip() == expected
    assert "capture_outcome=" + shown in page.get_attribute("#runs-table", "data-query")
    # The marking itself, for each confirmation (the run above has one of them), from the page's own module.
    marked = page.evaluate("""async () => {
        const { captureOutcomeCell } = await import("/dashboard/static/js/common.js");
        const text = (cell) => (typeof cell === "string" ? cell : cell.textContent + "|" + cell.className);
        return [text(captureOutcomeCell("bounced", false)), text(captureOutcomeCell("bounced", true)),
                text(captureOutcomeCell("passed", null)), text(captureOutcomeCell(null, null))];
    }""")
    assert marked == ["bounced (unconfirmed)|warn", "bounced", "passed", "–"]
    page.select_option("#filters select[name='capture_outcome']", other)
    page.wait_for_function(f"document.querySelector('#runs-table').dataset.query.includes('capture_outcome={other}')")
    assert page.locator(f"#runs-table tr[data-id='{simulation_id}']").count() == 0
    page.select_option("#filters select[name='capture_outcome']", "")
    page.select_option("#filters select[name='capture_outcome_confirmed']", opposite)
    page.wait_for_function("(q => !q.includes('capture_outcome=') && q.includes('capture_outcome_confirmed="
                           f"{opposite}'))(document.querySelector('#runs-table').dataset.query)")
    assert page.locator(f"#runs-table tr[data-id='{simulation_id}']").count() == 0


def test_campaign_page_shows_the_capture_probability_per_group(page, stack, artifacts):
    response = stack.client.post("/v1/campaigns", json=STUDY)
    assert response.status_code == 202, response.text
    campaign = wait_campaign(stack, response.json()["id"], timeout=200)
    summary = stack.client.get(f"/v1/campaigns/{campaign['id']}/capture").json()

    page.goto(f"/dashboard/campaigns/{campaign['id']}")
    page.wait_for_selector("body[data-ready='true']", timeout=60_000)
    assert page.locator("#capture-panel").is_visible()
    rows = page.locator("#capture-table tbody tr")
    assert rows.count() == len(summary["items"]) == 2
    for index, item in enumerate(summary["items"]):
        row = page.locator(f"#capture-table tr[data-index='{index}']")
        label = row.locator("td").first.text_content()
        assert all(str(v) in label or f"{v:g}" in label for v in item["group"].values()), (label, item["group"])
        cell = {key: row.locator(f"td[data-key='{key}']").text_content().strip()
                for key in ("members", "counted", "captured", "probability", "interval")}
        assert (cell["members"], cell["counted"], cell["captured"]) == (
            str(item["members"]), str(item["counted"]), str(item["captured"]))
        assert cell["probability"] == f"{100 * item['probability']:.1f} %"
        low, high = item["interval"]
        assert cell["interval"] == f"{100 * low:.1f} % – {100 * high:.1f} %"
        assert row.locator("td[data-key='undecided']").text_content().strip() == str(item["undecided"])
        assert row.locator("td[data-key='confirmed']").text_content().strip() == str(item["confirmed"])
    assert page.locator("#capture-undecided").is_hidden() == (sum(i["undecided"] for i in summary["items"]) == 0)
    outcomes = page.locator("#results-table tbody td:nth-child({})".format(
        1 + page.locator("#results-table th").all_text_contents().index("capture outcome"))).all_text_contents()
    rows = stack.client.get(f"/v1/campaigns/{campaign['id']}/results").json()["items"]
    assert outcomes == [row["capture_outcome"] if row["capture_outcome_confirmed"] is not False
                        else f"{row['capture_outcome']} (unconfirmed)" for row in rows]
    page.locator("#capture-panel").screenshot(path=str(artifacts / "14-campaign-capture.png"))

    # Cut before any decision: every member undecided, counted as a miss, and the page says so.
    cut = {**STUDY, "name": "capture cut by t_end", "base": {**STUDY["base"], "numerics": {
        **STUDY["base"]["numerics"], "t_end": 0.1}}, "design": {**STUDY["design"], "samples": 2, "for_each": {}}}
    response = stack.client.post("/v1/campaigns", json=cut)
    assert response.status_code == 202, response.text
    campaign = wait_campaign(stack, response.json()["id"], timeout=200)
    (item,) = stack.client.get(f"/v1/campaigns/{campaign['id']}/capture").json()["items"]
    assert (item["counted"], item["captured"], item["undecided"]) == (2, 0, 2)
    page.goto(f"/dashboard/campaigns/{campaign['id']}")
    page.wait_for_selector("body[data-ready='true']", timeout=60_000)
    row = page.locator("#capture-table tr[data-index='0']")
    assert row.locator("td[data-key='undecided']").text_content().strip() == "2"
    assert "warn" in row.locator("td[data-key='undecided']").get_attribute("class")
    note = page.locator("#capture-undecided")
    assert note.is_visible() and "2 member(s) not decided by numerics.t_end" in note.text_content()
