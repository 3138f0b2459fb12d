"""The dashboard end to end in headless Chromium, against the real API and a real worker process.

Flow: open the dashboard, submit the paper baseline from the form, watch it reach ``succeeded`` in the
table, open the run and check that the area plot (with its four metric marks), the LVLH paths, the 3D
view, tension and energy rendered; then a small campaign (2 materials x 2 speeds) and its per-material
plots, sensitivity and results tables. Screenshots are saved in ``artifacts/browser/``.
"""

from __future__ import annotations

import csv
import io
import json
import re

import pytest

from sim import Scenario
from tests.browser.canvas import hex_rgb, over_white, pixels
from tests.browser.conftest import shoot
from tests.service.stack import LONG_RUN, wait_until

pytestmark = [pytest.mark.browser, pytest.mark.integration, pytest.mark.timeout(240)]

SMALL_CAMPAIGN = {
    "name": "browser-2x2",
    "base": {"numerics": {"snapshot_count": 0}},
    "design": {
        "kind": "one_at_a_time",
        "for_each": {"net.material": ["kevlar", "zylon"]},
        "sweeps": {"bullets.speed": [10, 14]},
    },
}
"""Two materials x two shooting speeds of the baseline net (about half a second of work per member)."""

FINISHED = ("succeeded", "completed", "failed", "cancelled")


def wait_campaign(stack, campaign_id: str, timeout: float = 120.0) -> dict:
    def finished():
        body = stack.tn.campaign(campaign_id).model_dump(mode="json")
        return body if body["status"] in FINISHED else None

    return wait_until(finished, timeout=timeout, interval=0.5, what=f"campaign {campaign_id} to finish")


@pytest.fixture(scope="module")
def small_campaign(stack) -> dict:
    response = stack.client.post("/v1/campaigns", json=SMALL_CAMPAIGN)
    assert response.status_code == 202, response.text
    body = wait_campaign(stack, response.json()["id"])
    assert body["status"] == "succeeded", body
    return body


def test_pages_are_served_by_the_api(stack):
    root = stack.client.get("/", follow_redirects=False)
    assert root.status_code == 307 and root.headers["location"] == "/dashboard/"
    for path in ("/dashboard/", "/dashboard/simulations/x", "/dashboard/campaigns/", "/dashboard/campaigns/x"):
        page = stack.client.get(path)
        assert page.status_code == 200 and page.headers["content-type"].startswith("text/html"), path
        assert not re.search(r"(src|href)=\"https?://", page.text), f"{path} loads something from another origin"
    for path in (
        "/dashboard/static/vendor/uplot/uPlot.esm.js",
        "/dashboard/static/vendor/three/three.subset.min.js",
        "/dashboard/static/js/simulation.js",
        "/dashboard/static/css/dashboard.css",
    ):
        assert stack.client.get(path).status_code == 200, path
    # The form's defaults are the library's baseline, embedded in the page.
    text = stack.client.get("/dashboard/").text
    embedded = re.search(r'<script type="application/json" id="baseline">(.*?)</script>', text, re.S).group(1)
    assert json.loads(embedded) == Scenario().model_dump(mode="json")


def test_submit_the_baseline_from_the_form_and_open_the_run(page, stack, artifacts):
    page.goto("/")
    page.wait_for_url("**/dashboard/**")
    page.wait_for_selector("#form-fields select[data-path='net.material'] option[value='zylon']", state="attached")
    assert page.input_value("input[data-path='bullets.speed']") == "10"
    assert page.input_value("input[data-path='bullets.shooting_angle']") == "55"
    assert json.loads(page.input_value("#scenario-json")) == Scenario().model_dump(mode="json")
    shoot(page, artifacts, "01-simulations-form", full_page=False)

    before = stack.total()
    page.click("#submit-button")
    link = page.wait_for_selector("#submitted-link")
    simulation_id = link.text_content().strip()
    assert stack.total() == before + 1
    stored = stack.get(simulation_id)
    assert stored["scenario"] == Scenario().model_dump(mode="json"), "the form must submit the baseline unchanged"

    # The table polls the API: the row appears, then reaches succeeded without a reload.
    row = f"#runs-table tr[data-id='{simulation_id}']"
    page.wait_for_selector(row)
    page.wait_for_selector(f"{row}[data-status='succeeded']", timeout=90_000)
    max_area = stack.get(simulation_id)["metrics"]["max_area"]
    assert page.text_content(f"{row} td[data-key='max_area']").strip() == f"{max_area:.4g}"
    shoot(page, artifacts, "02-simulations-succeeded")

    page.click(f"{row} a.run-link")
    page.wait_for_url(f"**/dashboard/simulations/{simulation_id}")
    page.wait_for_selector("body[data-ready='true']", timeout=30_000)
    page.wait_for_function("document.querySelector('#net3d').dataset.rendered > 0")
    assert page.get_attribute("body", "data-draw-errors") is None
    shoot(page, artifacts, "03-run-baseline")
    page.locator("#net3d-panel").screenshot(path=str(artifacts / "04-run-net3d.png"))
    check_run_page(page, stack, simulation_id)


def check_run_page(page, stack, simulation_id: str) -> None:
    body = stack.get(simulation_id)
    metrics = body["metrics"]
    assert page.text_content("#sim-status .badge").strip() == "succeeded"
    card = page.text_content("#metrics [data-metric='max_area'] .v")
    assert card.startswith(f"{metrics['max_area']:.4g}"), card

    # Area against time: one uPlot canvas with the curve and the four metrics' marks.
    marks = page.get_attribute("#area-plot .time-plot", "data-marks").split()
    assert {"max-area", "deployment-time", "threshold", "effective-period"} <= set(marks), marks
    area = pixels(
        page,
        "#area-plot canvas",
        {
            "curve": hex_rgb("#2563eb"),
            "max-area point": hex_rgb("#dc2626"),
            "deployment-time line": hex_rgb("#9333ea"),
            "threshold line": hex_rgb("#ea580c"),
            "effective-period band": over_white("#16a34a", 0.16),
        },
        tolerance=12,
    )
    assert area["colours"] > 20, area
    for name, count in area["counts"].items():
        assert count > 30, f"{name}: only {count} pixels of its colour in the area plot ({area})"
    legend = page.text_content("#area-plot .plot-legend")
    for words in ("effective period", "deployment time", "effective threshold", "maximum area"):
        assert words in legend, legend

    # Centre of mass and bullets in LVLH: two projections with five paths each.
    for selector in ("#path-yx", "#path-yz"):
        assert page.get_attribute(f"{selector} .xy", "data-series") == "5"
        drawn = pixels(page, f"{selector} canvas", {"com": hex_rgb("#111827")}, tolerance=30)
        assert drawn["colours"] > 10 and drawn["counts"]["com"] > 50, (selector, drawn)

    # Tension and energy plots drew their curves.
    for selector in ("#tension-plot canvas", "#energy-plot canvas"):
        drawn = pixels(page, selector)
        assert drawn["colours"] > 10, (selector, drawn)

    # The 3D view: WebGL canvas with the cables (light blue) on the dark background.
    view = page.locator("#net3d")
    assert view.get_attribute("data-renderer") == "webgl"
    assert int(view.get_attribute("data-snapshots")) == body["scenario"]["numerics"]["snapshot_count"]
    cables = hex_rgb("#7dd3fc")
    net = pixels(page, "#net3d canvas", {"cable": cables, "background": hex_rgb("#0b1220")}, tolerance=40)
    assert net["counts"]["cable"] > 500, net
    assert net["counts"]["background"] > 0.3 * net["width"] * net["height"], net

    # Scrubbing to the first snapshot shows the folded net: the picture changes.
    page.eval_on_selector("#scrub", "s => { s.value = '0'; s.dispatchEvent(new Event('input')); }")
    page.wait_for_function("document.querySelector('#net3d').dataset.frame === '0'")
    page.wait_for_timeout(200)
    folded = pixels(page, "#net3d canvas", {"cable": cables}, tolerance=40)
    assert folded["counts"]["cable"] < net["counts"]["cable"], (folded, net)
    # Playing runs through the snapshots.
    page.click("#play")
    page.wait_for_function(
        "(v => Number(v.dataset.frame) >= Number(v.dataset.snapshots) - 1)(document.querySelector('#net3d'))",
        timeout=20_000,
    )

    # The scenario and the download links.
    assert json.loads(page.text_content("#scenario")) == body["scenario"]
    csv_text = page.request.get(page.get_attribute("#download-csv", "href")).text()
    header = next(csv.reader(io.StringIO(csv_text)))
    assert {"time", "area", "com_x", "bullet0_y", "tension", "energy_kinetic"} <= set(header)
    snapshots = page.request.get(page.get_attribute("#download-snapshots", "href")).json()
    assert len(snapshots["time"]) == int(view.get_attribute("data-snapshots"))


def test_curved_cables_are_drawn_as_polylines(page, stack, artifacts):
    # Also a target 5 m ahead: marked in the 3D view and the LVLH paths, capture time on the area plot.
    scenario = Scenario().with_overrides(
        {"net.segments_per_cable": 2, "numerics.snapshot_count": 12, "approach.target_distance": 5.0}
    )
    simulation_id = stack.submit(scenario.model_dump(mode="json"))
    page.goto(f"/dashboard/simulations/{simulation_id}")
    page.wait_for_selector("body[data-final]", timeout=90_000)
    assert page.get_attribute("body", "data-final") == "succeeded"
    page.wait_for_selector("body[data-ready='true']")
    page.wait_for_function("document.querySelector('#net3d').dataset.rendered > 0")
    view = page.locator("#net3d")
    n = scenario.net.knots_per_side
    assert int(view.get_attribute("data-polylines")) == 2 * n * (n - 1)
    assert int(view.get_attribute("data-max-polyline-length")) == 3, "each cable is knot - middle - knot"
    assert int(view.get_attribute("data-points")) == n * n + 2 * n * (n - 1)
    net = pixels(page, "#net3d canvas", {"cable": hex_rgb("#7dd3fc"), "target": hex_rgb("#22d3ee")}, tolerance=20)
    assert net["counts"]["cable"] > 500 and net["counts"]["target"] > 20, net
    assert page.get_attribute("body", "data-draw-errors") is None
    assert page.get_attribute("#path-yx .xy", "data-series") == "6", "four bullets, the centre of mass, the target"
    capture = stack.get(simulation_id)["metrics"]["capture_time"]
    if capture is not None:
        assert "capture-time" in page.get_attribute("#area-plot .time-plot", "data-marks")
        assert page.locator("#metrics [data-metric='capture_time']").count() == 1
    page.locator("#net3d-panel").screenshot(path=str(artifacts / "05-run-curved-cables.png"))


def test_invalid_input_names_the_field_and_queues_nothing(page, stack):
    page.goto("/dashboard/")
    speed = page.locator("input[data-path='bullets.speed']")
    speed.wait_for()
    before = stack.total()
    speed.fill("-3")
    speed.dispatch_event("change")
    page.click("#submit-button")
    page.wait_for_selector("#submit-message.error")
    assert "bullets.speed" in page.text_content("#submit-message")
    assert "invalid" in speed.get_attribute("class")
    assert stack.total() == before
    page.click("#reset-button")
    assert page.input_value("input[data-path='bullets.speed']") == "10"
    # The full JSON and the form are one scenario: an edit in either shows in the other.
    page.click("#json-details summary")
    edited = json.loads(page.input_value("#scenario-json"))
    edited["bullets"]["shooting_angle"] = 40.0
    page.fill("#scenario-json", json.dumps(edited))
    assert page.input_value("input[data-path='bullets.shooting_angle']") == "40"
    page.select_option("select[data-path='net.material']", "zylon")
    assert json.loads(page.input_value("#scenario-json"))["net"]["material"] == "zylon"


def test_filters_and_sorting_of_stored_runs(page, stack, small_campaign, artifacts):
    # The campaign's members only (other tests store runs too), zylon ones, by ascending speed.
    page.goto(f"/dashboard/?campaign_id={small_campaign['id']}&material=zylon&sort=speed")
    page.wait_for_selector("#runs-table tbody tr[data-id]")
    rows = page.locator("#runs-table tbody tr[data-id]")
    materials = rows.locator("td[data-key='material']").all_text_contents()
    assert materials and set(materials) == {"zylon"}, materials
    speeds = [float(s) for s in rows.locator("td[data-key='speed']").all_text_contents()]
    assert speeds == sorted(speeds) and speeds[0] == 10 and speeds[-1] == 14, speeds

    # A range filter typed into the form: only the 14 m/s zylon member is left.
    page.fill("#filters input[name='speed_min']", "12")
    page.press("#filters input[name='speed_min']", "Enter")
    page.wait_for_function("document.querySelectorAll('#runs-table tbody tr[data-id]').length === 1")
    assert page.locator("#runs-table tbody tr[data-id] td[data-key='speed']").text_content().strip() == "14"
    assert "speed_min=12" in page.url
    # Sorting by clicking a header: descending maximum area.
    page.fill("#filters input[name='speed_min']", "")
    page.select_option("#filters select[name='material']", "")
    page.wait_for_function("document.querySelectorAll('#runs-table tbody tr[data-id]').length === 4")
    page.click("#runs-table th[data-key='max_area']")
    page.wait_for_selector("#runs-table th.sorted-desc[data-key='max_area']")
    page.wait_for_selector("#runs-table[data-sort='-max_area']")
    cells = page.locator("#runs-table tbody td[data-key='max_area']").all_text_contents()
    areas = [float(a) for a in cells if a != "–"]
    assert areas == sorted(areas, reverse=True), areas
    shoot(page, artifacts, "06-simulations-filtered")


def test_campaign_members_are_hidden_until_asked_for_with_their_campaign_shown(page, stack, small_campaign, artifacts):
    page.goto("/dashboard/")
    page.wait_for_selector("#runs-table[data-query]")
    page.wait_for_selector("#runs-table tbody tr")
    assert page.locator("#runs-table tbody a.campaign-link").count() == 0  # no member among the runs
    page.check("#filters input[name='include_members']")
    page.wait_for_selector("#runs-table[data-query*='include_members=true']")
    page.wait_for_selector(f"#runs-table tbody a.campaign-link[href='/dashboard/campaigns/{small_campaign['id']}']")
    texts = page.locator("#runs-table tbody td[data-key='campaign']").all_text_contents()
    assert any(t.startswith(small_campaign["id"][:8] + " #") for t in texts), texts
    assert "include_members=true" in page.url
    shoot(page, artifacts, "06b-simulations-with-members")


def test_campaign_page_plots_each_output_per_material(page, stack, small_campaign, artifacts):
    campaign_id = small_campaign["id"]
    page.goto(f"/dashboard/campaigns/{campaign_id}")
    page.wait_for_selector("body[data-ready='true']", timeout=60_000)
    assert page.text_content("#campaign-status .badge").strip() == "succeeded"
    assert page.text_content("#campaign-counts [data-count='succeeded'] .v").strip() == "4"

    # One row of figures for the swept input, one figure per deployment metric, one line per material.
    figures = page.locator("#figures")
    assert figures.get_attribute("data-inputs") == "bullets.speed"
    assert set(figures.get_attribute("data-materials").split()) == {"kevlar", "zylon"}
    outputs = ("max_area", "deployment_time", "travelling_distance", "effective_period")
    for output in outputs:
        figure = f"#figures .fig[data-input='bullets.speed'][data-output='{output}']"
        assert page.get_attribute(f"{figure} .xy", "data-lines") == "2", output
        colours = {"kevlar": hex_rgb("#dc2626"), "zylon": hex_rgb("#16a34a")}
        drawn = pixels(page, f"{figure} canvas", colours, tolerance=30)
        assert drawn["counts"]["kevlar"] > 40 and drawn["counts"]["zylon"] > 40, (output, drawn)
        assert page.locator(f"{figure} .plot-legend > span").all_text_contents() == ["kevlar", "zylon"]

    # Sensitivity: one row per material for the speed sweep, a percentage per output, as the API says.
    sensitivity = stack.client.get(f"/v1/campaigns/{campaign_id}/sensitivity").json()["items"]
    for material in ("kevlar", "zylon"):
        row = page.locator(f"#sensitivity-table tr[data-material='{material}'][data-input='bullets.speed']")
        assert row.count() == 1
        expected = next(r for r in sensitivity if r["material"] == material and r["output"] == "deployment_time")
        cells = row.locator("td").all_text_contents()
        assert f"{100 * expected['dependency']:+.2f} %".replace("+-", "-") in cells, (cells, expected)

    # Results: one row per member, with the CSV download giving the same; no capture columns or panel
    # for members without a target.
    assert page.locator("#results-table tbody tr").count() == 4
    assert page.locator("#results-table th[title='capture_outcome']").count() == 0
    assert page.locator("#capture-panel").is_hidden()
    csv_text = page.request.get(page.get_attribute("#results-csv", "href")).text()
    rows = list(csv.DictReader(io.StringIO(csv_text)))
    assert len(rows) == 4 and {r["net.material"] for r in rows} == {"kevlar", "zylon"}
    shoot(page, artifacts, "07-campaign")
    page.locator("#figures-panel").screenshot(path=str(artifacts / "08-campaign-figures.png"))

    # Its members in the simulations table, through the campaign_id filter.
    page.click("#members-link")
    page.wait_for_selector(f"#runs-table[data-query*='campaign_id={campaign_id}']")
    assert page.locator("#runs-table tbody tr[data-id]").count() == 4


def test_campaign_submitted_from_the_campaigns_page(page, stack, artifacts):
    page.goto("/dashboard/campaigns/")
    page.click("[data-example='small']")
    spec = json.loads(page.input_value("#campaign-json"))
    assert spec["design"]["for_each"]["net.material"] == ["kevlar", "zylon"]
    page.click("#campaign-submit")
    link = page.wait_for_selector("#campaign-link")
    campaign_id = link.text_content().strip()
    page.wait_for_selector(f"#campaigns-table tr[data-id='{campaign_id}']")
    link.click()
    page.wait_for_url(f"**/dashboard/campaigns/{campaign_id}")
    # Progress is polled until the campaign finishes.
    page.wait_for_selector("body[data-final]", timeout=120_000)
    assert page.get_attribute("body", "data-final") == "succeeded"
    assert page.text_content("#campaign-progress-text").startswith("4 / 4")
    page.goto("/dashboard/campaigns/")
    page.wait_for_selector(f"#campaigns-table tr[data-id='{campaign_id}'][data-status='succeeded']")
    shoot(page, artifacts, "09-campaigns-list")


def test_failed_run_shows_its_reason(page, stack, artifacts):
    # A valid run that cannot finish within the worker's soft time limit (conftest.SOFT_TIME_LIMIT, 30 s): the
    # ANCF engine at 1e-5 s steps on a 3 x 3 net for 25 s without the early stop (about 1 s of wall time per
    # 0.2 s simulated, ~2 min). (No scenario inside the bounds blows up mid-run any more: the mass-spring
    # step accounts for damping, the ANCF step control bounds the energy balance or validation refuses the
    # step.)
    scenario = Scenario.model_validate({
        "engine": "ancf", "net": {"knots_per_side": 3}, "ancf": {"max_time_step": 1e-5},
        "numerics": {"t_end": 25.0, "stop_after_first_expansion": False, "output_interval": 0.01,
                     "snapshot_count": 0},
    })
    simulation_id = stack.submit(scenario.model_dump(mode="json"))
    page.goto(f"/dashboard/simulations/{simulation_id}")
    page.wait_for_selector("body[data-final]", timeout=150_000)
    assert page.get_attribute("body", "data-final") == "failed"
    body = stack.get(simulation_id)
    assert "soft time limit" in body["error"]["message"]
    shown = page.text_content("#metrics")
    assert body["error"]["message"] in shown
    if body["error"]["field"]:
        assert body["error"]["field"] in shown
    assert page.locator("#results").is_hidden(), "no plots for a run without outputs"
    assert page.locator("#download-csv").count() == 0


def test_live_progress_and_cancel_from_the_run_page(page, stack, artifacts):
    simulation_id = stack.submit(LONG_RUN)
    page.goto(f"/dashboard/simulations/{simulation_id}")
    # The page polls: the run is seen running with its progress, then cancelled from the page.
    page.wait_for_selector("#sim-status .badge.running", timeout=60_000)
    page.wait_for_function(
        "(b => b && parseFloat(b.style.width) > 0)(document.querySelector('#sim-status .progress > span'))",
        timeout=30_000,
    )
    shoot(page, artifacts, "10-run-in-progress", full_page=False)
    page.click("#sim-actions button.danger")
    page.wait_for_selector("body[data-final]", timeout=30_000)
    assert page.get_attribute("body", "data-final") == "cancelled"
    assert stack.get(simulation_id)["status"] == "cancelled"


NO_WEBGL = """
const original = HTMLCanvasElement.prototype.getContext;
HTMLCanvasElement.prototype.getContext = function (kind, ...rest) {
  return /webgl/i.test(kind) ? null : original.call(this, kind, ...rest);
};
"""


def test_net_view_without_webgl_falls_back_to_a_2d_projection(page, stack, artifacts):
    simulation_id = stack.submit({"numerics": {"snapshot_count": 8}, "approach": {"target_distance": 5.0}})
    assert stack.wait_status(simulation_id, ("succeeded", "failed"))["status"] == "succeeded"
    page.add_init_script(NO_WEBGL)
    page.goto(f"/dashboard/simulations/{simulation_id}")
    page.wait_for_selector("body[data-ready='true']", timeout=30_000)
    page.wait_for_function("document.querySelector('#net3d').dataset.rendered > 0")
    assert page.get_attribute("#net3d", "data-renderer") == "canvas2d"
    net = pixels(page, "#net3d canvas", {"cable": hex_rgb("#7dd3fc")}, tolerance=40)
    assert net["counts"]["cable"] > 300, net
    page.eval_on_selector("#scrub", "s => { s.value = '0'; s.dispatchEvent(new Event('input')); }")
    page.wait_for_function("document.querySelector('#net3d').dataset.frame === '0'")
    page.locator("#net3d-panel").screenshot(path=str(artifacts / "11-run-net-2d-fallback.png"))


def test_run_page_shows_the_quality_flags_and_error_bars(page, stack, artifacts):
    # A verified run (numerics.verify: error bars) and a run whose window is cut by t_end (flags).
    verified = stack.submit({"net": {"knots_per_side": 5}, "numerics": {"verify": True, "snapshot_count": 4}})
    cut = stack.submit({"net": {"knots_per_side": 5}, "numerics": {"t_end": 0.3, "snapshot_count": 4}})
    plain = stack.submit({"net": {"knots_per_side": 5}, "numerics": {"snapshot_count": 4}})
    page.goto(f"/dashboard/simulations/{verified}")
    page.wait_for_selector("body[data-final]", timeout=90_000)
    assert page.get_attribute("body", "data-final") == "succeeded"
    metrics = stack.get(verified)["metrics"]
    for name in ("max_area", "deployment_time", "travelling_distance", "effective_period"):
        bar = page.locator(f"#metrics [data-error-bar='{name}']")
        assert bar.count() == 1, name
        shown = float(re.search(r"±\s*([0-9.]+)\s*%", bar.inner_text()).group(1))
        assert shown == pytest.approx(100 * metrics["numerical_error"][name], abs=0.006), name
    converged = page.locator("#quality [data-flag='converged']")
    assert converged.get_attribute("data-value") == str(metrics["converged"]).lower()
    sampling = page.locator("#quality [data-flag='sampling_resolved']")
    assert sampling.get_attribute("data-value") == str(metrics["sampling_resolved"]).lower() == "true"
    page.locator("#metrics").screenshot(path=str(artifacts / "11-run-quality-flags.png"))

    page.goto(f"/dashboard/simulations/{cut}")
    page.wait_for_selector("body[data-final]", timeout=90_000)
    assert stack.get(cut)["metrics"]["peak_found"] is False
    assert page.locator("#quality [data-flag='peak_found']").get_attribute("data-value") == "false"
    assert page.locator("#quality [data-flag='converged']").get_attribute("data-value") == "false"
    assert "no peak" in page.locator("#quality [data-flag='peak_found']").inner_text()
    assert page.locator("#metrics [data-error-bar]").count() == 0  # no verify, no error bars
    assert page.locator("#metrics [data-estimated-error]").count() == 0  # no peak: no comparison was made

    # Without verify, the guarantee's estimated error (from its companion run) beside each metric.
    page.goto(f"/dashboard/simulations/{plain}")
    page.wait_for_selector("body[data-final]", timeout=90_000)
    estimated = stack.get(plain)["metrics"]["estimated_error"]
    # The largest tension and strain too, without a limit (sim.accuracy.PEAK_FIGURES).
    for name in ("max_area", "deployment_time", "travelling_distance", "effective_period", "peak_tension",
                 "peak_strain"):
        shown = page.locator(f"#metrics [data-estimated-error='{name}']").inner_text()
        assert float(re.search(r"([0-9.]+)\s*%", shown).group(1)) == pytest.approx(100 * estimated[name], abs=0.006)
