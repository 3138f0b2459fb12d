"""Capture probability of a campaign's members: per ``for_each`` group (or the whole campaign without one)
the count of members that ran, how many were captured, ``p = k / n`` and its 95 % Wilson score interval
(SPEC section 9): ``(p + z^2/2n +- z sqrt(p (1 - p) / n + z^2 / 4n^2)) / (1 + z^2 / n)``, ``z = 1.96``.

Members that failed, or ran without a target (``captured`` None), are counted apart and left out of ``n``.
Each group also counts the outcomes of its ``n`` members (``outcomes``: captured, passed, bounced,
undecided). An *undecided* member (neither captured nor passed nor bounced by ``numerics.t_end``) counts as not
captured: the probability is that of a capture by ``t_end``, and ``undecided`` says how many of the misses a
longer ``t_end`` could still turn into captures. ``confirmed`` counts the n members whose capture outcome every
run of their accuracy guarantee reached (``metrics.capture_outcome_confirmed``): the others' outcomes rest on one
run, or on runs that disagreed.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

from sim.campaign.designs import Member

OUTCOMES = ("captured", "passed", "bounced", "undecided")
"""The capture outcomes of a run with a target (sim.capture.outcome)."""

Z_95 = 1.959963984540054
"""Standard-normal quantile of a two-sided 95 % interval [-]."""


def wilson_interval(captured: int, count: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion ``captured / count`` (``(0, 1)`` for no members)."""
    if count <= 0:
        return 0.0, 1.0
    p = captured / count
    z2 = z * z
    centre = p + z2 / (2 * count)
    half = z * math.sqrt(p * (1 - p) / count + z2 / (4 * count * count))
    scale = 1 + z2 / count
    return max(0.0, (centre - half) / scale), min(1.0, (centre + half) / scale)


def capture_summary(members: Sequence[Member], rows: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """One entry per ``for_each`` group in the members' order: ``group``, ``members``, ``counted`` (n),
    ``captured`` (k), ``probability``, ``interval`` (95 % Wilson), ``not_counted`` (failed or no outcome),
    ``outcomes`` (of the n: each outcome's count), ``undecided`` (its undecided count) and ``confirmed`` (of the
    n: members whose outcome the runs compared with it reached too).

    ``rows`` are results-table rows (``member``, ``status``, ``captured``, ``capture_outcome``,
    ``capture_outcome_confirmed``), any order, possibly partial.
    """
    by_index = {row["member"]: row for row in rows}
    groups: dict[tuple, dict[str, Any]] = {}
    for member in members:
        key = tuple(sorted((k, str(v)) for k, v in member.group.items()))
        entry = groups.setdefault(key, {"group": dict(member.group), "members": 0, "counted": 0, "captured": 0,
                                        "not_counted": 0, "outcomes": dict.fromkeys(OUTCOMES, 0), "confirmed": 0})
        entry["members"] += 1
        row = by_index.get(member.index)
        if row is None:
            continue
        outcome = row.get("captured")
        if row.get("status") != "succeeded" or outcome is None:
            entry["not_counted"] += 1
            continue
        entry["counted"] += 1
        entry["captured"] += int(bool(outcome))
        entry["confirmed"] += int(row.get("capture_outcome_confirmed") is True)
        decision = row.get("capture_outcome") or ("captured" if outcome else None)
        if decision is not None:
            entry["outcomes"][decision] = entry["outcomes"].get(decision, 0) + 1
    out = []
    for entry in groups.values():
        n, k = entry["counted"], entry["captured"]
        entry["probability"] = k / n if n else None
        entry["interval"] = wilson_interval(k, n) if n else None
        entry["undecided"] = entry["outcomes"]["undecided"]
        out.append(entry)
    return out
