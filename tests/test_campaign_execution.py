"""The campaign execution path (``sim.campaign.execution``, over ``sim.simulate_batch``'s hooks): each
member's outcome is delivered as soon as its lane finishes, a member can be stopped between chunks of steps
(running in a lane, waiting for one, or running alone), the others keep the results of their own runs; and
the one chunk-size rule."""

from __future__ import annotations

import pytest

from sim import Scenario, simulate, simulate_batch
from sim.campaign.execution import chunk_size, member_scenarios, run_members
from sim.campaign.results import outcome_of
from sim.massspring.batch import LANES

pytestmark = pytest.mark.usefixtures("lane_groups_of_four")

TINY = {"net.knots_per_side": 3, "numerics.output_interval": 0.01, "numerics.snapshot_count": 0,
        "numerics.stop_after_first_expansion": False}


def tiny(t_end: float, speed: float = 12.0, **more) -> Scenario:
    return Scenario().with_overrides({**TINY, "numerics.t_end": t_end, "bullets.speed": speed, **more})


class Stop(Exception):
    pass


def test_each_outcome_arrives_when_its_lane_finishes_while_the_others_run():
    durations = [0.4, 0.1, 0.3, 0.2, 0.05, 0.25]
    scenarios = [tiny(t) for t in durations]
    running_seen: list[set[int]] = []
    delivered: list[tuple[int, set[int]]] = []

    def check(running):
        running_seen.append(set(running))
        return {}

    def on_result(index, result):
        # The lanes still running at the last check before this result.
        delivered.append((index, set(running_seen[-1])))

    results = simulate_batch(scenarios, on_result=on_result, check=check)
    assert [index for index, _ in delivered] == sorted(range(6), key=lambda k: durations[k])
    for index, still_running in delivered[:-1]:
        longer = {k for k in range(6) if durations[k] > durations[index]}
        assert longer <= still_running  # delivered before the longer members finished
    for k, result in enumerate(results):
        assert result.metrics == simulate(scenarios[k]).metrics


def test_check_stops_a_lane_a_waiting_member_and_a_member_run_alone():
    lanes = [tiny(0.2, speed=10.0 + k) for k in range(LANES + 2)]  # two members wait for a free lane
    alone = tiny(0.2, **{"net.knots_per_side": 4})  # a group of one: run with simulate()
    scenarios = [*lanes, alone]
    last = len(scenarios) - 1
    calls = []

    def check(running):
        calls.append(dict(running))
        assert all(seconds >= 0.0 for seconds in running.values())
        if len(calls) == 2:  # after the first chunk: stop lane 0 and the last member waiting for a lane
            return {0: Stop("lane"), LANES + 1: Stop("waiting")}
        if last in running:  # the lone member, between its chunks
            return {last: Stop("alone")}
        return {}

    results = simulate_batch(scenarios, on_result=lambda *_: None, check=check)
    assert str(results[0]) == "lane" and str(results[LANES + 1]) == "waiting" and str(results[last]) == "alone"
    assert 0 in calls[1] and LANES + 1 not in calls[1]  # lane 0 was running, the other one waiting
    assert calls[-1] == {last: calls[-1][last]}  # the lone member was asked about, alone
    for k in range(1, LANES + 1):
        assert results[k].metrics == simulate(scenarios[k]).metrics  # bit for bit, as run alone


def test_each_member_reports_its_own_progress_in_a_lane_and_alone():
    """Members in lanes reported no progress of their own (the worker showed 0 % until they finished): each
    member's fraction of its t_end now comes after each chunk of steps, rising, before its outcome."""
    durations = [0.3, 0.1, 0.2, 0.15, 0.25]
    scenarios = [tiny(t, speed=10.0 + t * 10.0) for t in durations]
    scenarios.append(tiny(0.2, **{"net.knots_per_side": 4}))  # a group of one: run alone
    events: list[tuple[str, str, float]] = []
    run_members(
        [(f"m{k}", s) for k, s in enumerate(scenarios)],
        on_result=lambda key, result: events.append(("result", key, result.metrics.simulated_time)),
        on_progress=lambda key, fraction: events.append(("progress", key, fraction)),
    )
    for k, scenario in enumerate(scenarios):
        mine = [(kind, value) for kind, key, value in events if key == f"m{k}"]
        fractions = [value for kind, value in mine if kind == "progress"]
        assert mine[-1][0] == "result" and len(fractions) == len(mine) - 1  # all progress before the result
        assert len(fractions) >= 2 and 0.0 < fractions[0] < 1.0
        assert fractions == sorted(fractions) and len(set(fractions)) == len(fractions)
        assert fractions[-1] == pytest.approx(mine[-1][1] / scenario.numerics.t_end, rel=1e-12) == 1.0
    # The longest lane still reported while the shorter ones had finished.
    first_result = next(n for n, event in enumerate(events) if event[0] == "result")
    assert any(event[:2] == ("progress", "m0") for event in events[first_result:])


def test_run_members_reports_invalid_overrides_and_keys_outcomes():
    base = Scenario().with_overrides({**TINY, "numerics.t_end": 0.1}).model_dump(mode="json")
    overrides = [("a", {"bullets.speed": 11.0}), ("b", {"bullets.speed": -1.0})]
    overrides += [(f"m{k}", {"bullets.speed": 12.0 + k}) for k in range(4)]  # a lane group
    got = {}
    run_members(member_scenarios(base, overrides), lambda key, result: got.setdefault(key, outcome_of(result)))
    assert set(got) == {key for key, _ in overrides}
    assert got["b"]["status"] == "failed" and "bullets.speed" in got["b"]["error"]
    expected = simulate(Scenario.model_validate(base).with_overrides({"bullets.speed": 13.0})).metrics
    assert got["m1"]["outputs"]["max_area"] == expected.max_area


@pytest.mark.parametrize(
    ("members", "workers", "expected"),
    [(10, 1, 8), (88, 2, 16), (1000, 2, 48), (3, 2, 3), (200, 2, 32), (0, 1, 1)],
)
def test_chunks_are_whole_lane_sets_about_four_per_worker(members, workers, expected):
    assert chunk_size(members, workers) == expected


def test_check_stops_a_member_waiting_for_its_companion_and_one_in_its_companion_lane(monkeypatch):
    """A lane member's outcome is final only after its companion's lane: meanwhile ``check`` can stop it,
    waiting (another group's first runs going on) or running its companion; the charged time includes its
    first run."""
    from sim.massspring import batch

    batches: list = []
    run_group = batch.run_lanes

    def spy(members, *rest):
        batches.append([index for index, _ in members])
        return run_group(members, *rest)

    monkeypatch.setattr(batch, "run_lanes", spy)
    rk4 = [tiny(0.3, speed=s, **{"numerics.stop_after_first_expansion": True}) for s in (10.0, 12.0, 18.0, 20.0)]
    verlet = [tiny(0.1, speed=s, **{"numerics.integrator": "verlet"}) for s in (11.0, 13.0, 15.0, 17.0)]
    scenarios = [*rk4, *verlet]
    seen: dict[tuple[int, int], list[float]] = {}  # (batch, index) -> charged seconds asked about

    def check(running):
        for index, seconds in running.items():
            seen.setdefault((len(batches), index), []).append(seconds)
        if len(batches) == 2:  # the Verlet group's first runs: the RK4 members wait for their companions
            return {0: Stop("waiting")}
        if len(batches) >= 3 and 1 in running:
            return {1: Stop("companion")}
        return {}

    results = simulate_batch(scenarios, check=check)
    assert batches[:2] == [[0, 1, 2, 3], [4, 5, 6, 7]] and 1 in batches[2]  # the companions' lanes
    assert str(results[0]) == "waiting" and str(results[1]) == "companion"
    # In its companion's lane, member 1 is charged its first run's time as well.
    assert min(seen[(3, 1)]) >= max(seen[(1, 1)]) > 0.0
    for k in range(2, len(scenarios)):
        assert results[k].metrics == simulate(scenarios[k]).metrics
