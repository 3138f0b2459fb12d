"""Sensitivity tables of a campaign's outputs to its inputs.

One-at-a-time designs (the paper's univariate study) use the dependency of SPEC section 8,

    D = (dO / O_1) / (dI / I_1),   dO = O_2 - O_1,  dI = I_2 - I_1,

between the two ends of each sweep (``I_1`` the first listed value, ``I_2`` the last; ``O_1``, ``O_2`` the
output there), per material (and per value of any other ``for_each`` path). ``D`` is a fraction:
-0.3561 means the output falls by 35.61 % of its starting value per 100 % rise of the input (a power law
``O = c I^p`` gives ``D = ((I_2/I_1)^p - 1) / ((I_2 - I_1)/I_1)``, which tends to ``p`` for small steps).

Sampled designs (Monte Carlo, Latin hypercube, and grids) use global measures over all succeeded members:
the standardised regression coefficients (SRC: the least-squares coefficients of the output on the
inputs, each scaled by its sample standard deviation; for a linear model ``O = sum b_k I_k`` with
independent inputs ``SRC_k = b_k std(I_k) / std(O)``, and ``sum SRC_k^2 = R^2``), and Spearman's rank
correlation of the output with each input (``scipy.stats.spearmanr``), which also catches monotonic
non-linear dependence. Non-numeric varied inputs (a material name) split the members into groups.

Rows are plain dicts ready for JSON or CSV; an undefined value (a failed end of a sweep, a zero starting
value, a constant output) is None.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from sim.campaign.designs import CampaignSpec, OneAtATimeDesign

SENSITIVITY_OUTPUTS: tuple[str, ...] = (
    "max_area",
    "deployment_time",
    "travelling_distance",
    "effective_period",
    "peak_tension",
    "peak_strain",
    "com_speed",
)
"""Outputs of a sensitivity table unless others are asked for: the four metrics of SPEC section 7, the
cable loads and the net's speed at deployment."""


TABLE_FIELDS = ("material", "input", "output", "dependency", "input_start", "input_end", "output_start",
                "output_end", "src", "spearman", "spearman_pvalue", "r2", "samples")
"""The sensitivity table's own keys; any other key of a row is a grouping path of the design (a ``for_each``
path or a non-numeric varied input) with the group's value."""


def dependency(input_start: float, input_end: float, output_start: float, output_end: float) -> float | None:
    """``D = ((O_2 - O_1)/O_1) / ((I_2 - I_1)/I_1)`` [-]; None where undefined (``I_1 = 0``, ``I_2 = I_1``,
    ``O_1 = 0`` or a non-finite value)."""
    values = (input_start, input_end, output_start, output_end)
    if any(v is None or not math.isfinite(v) for v in values):
        return None
    if input_start == 0.0 or input_end == input_start or output_start == 0.0:
        return None
    return ((output_end - output_start) / output_start) / ((input_end - input_start) / input_start)


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or value is None:
        return None
    if isinstance(value, int | float | np.integer | np.floating):
        value = float(value)
        return value if math.isfinite(value) else None
    return None


def _material_of(row: dict[str, Any], base_material: str | None) -> Any:
    return row.get("net.material", base_material)


def _base_material(spec: CampaignSpec | None) -> str | None:
    return spec.base.net.material.name if spec is not None else None


def one_at_a_time_sensitivity(
    spec: CampaignSpec,
    rows: Sequence[dict[str, Any]],
    outputs: Sequence[str] = SENSITIVITY_OUTPUTS,
) -> list[dict[str, Any]]:
    """Dependency ``D`` of each output on each swept input, per ``for_each`` group.

    Parameters
    ----------
    spec : the campaign (its design must be ``one_at_a_time``)
    rows : results-table rows (see :mod:`sim.campaign.results`): ``member``, ``status``, ``sweep``, the
        varied inputs by path and the outputs by name
    outputs : output columns to report

    Returns
    -------
    Rows ``{"material", [other for_each paths], "input", "output", "dependency", "input_start",
    "input_end", "output_start", "output_end"}`` in the order group, sweep, output.
    """
    design = spec.design
    if not isinstance(design, OneAtATimeDesign):
        raise ValueError("one_at_a_time_sensitivity needs a one_at_a_time design")
    base_material = _base_material(spec)
    group_paths = list(design.for_each)
    # Group rows by their for_each values as they appear in the table (first-seen order).
    groups: dict[tuple, dict[str, list[dict[str, Any]]]] = {}
    for row in sorted(rows, key=lambda r: r["member"]):
        key = tuple(_hashable(row.get(path)) for path in group_paths)
        groups.setdefault(key, {}).setdefault(row.get("sweep"), []).append(row)
    table = []
    for key, sweeps in groups.items():
        for path in design.sweeps:
            members = sweeps.get(path)
            if not members:
                continue
            first, last = members[0], members[-1]
            i1, i2 = _number(first.get(path)), _number(last.get(path))
            if i1 is None or i2 is None:
                continue  # a non-numeric sweep (e.g. of a material) has no relative change
            ok = first.get("status") == "succeeded" and last.get("status") == "succeeded"
            for output in outputs:
                o1 = _number(first.get(output)) if ok else None
                o2 = _number(last.get(output)) if ok else None
                entry: dict[str, Any] = {"material": _material_of(first, base_material)}
                for gpath, gvalue in zip(group_paths, key, strict=True):
                    if gpath != "net.material":
                        entry[gpath] = gvalue
                entry.update(
                    input=path,
                    output=output,
                    dependency=dependency(i1, i2, o1, o2) if ok else None,
                    input_start=i1,
                    input_end=i2,
                    output_start=o1,
                    output_end=o2,
                )
                table.append(entry)
    return table


def standardised_regression(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, float] | None:
    """SRCs and R^2 of the least-squares fit of ``y`` (n,) on the columns of ``x`` (n, k).

    None when there are too few samples (``n <= k + 1``) or ``y`` is constant. A constant column gets
    coefficient NaN.
    """
    n, k = x.shape
    if n <= k + 1:
        return None
    y_std = y.std(ddof=1)
    if not y_std > 0.0:
        return None
    x_std = x.std(axis=0, ddof=1)
    usable = x_std > 0.0
    src = np.full(k, np.nan)
    if not usable.any():
        return src, 0.0
    xs = (x[:, usable] - x[:, usable].mean(axis=0)) / x_std[usable]
    ys = (y - y.mean()) / y_std
    coefficients, *_ = np.linalg.lstsq(xs, ys, rcond=None)
    residual = ys - xs @ coefficients
    r2 = 1.0 - float(residual @ residual) / float(ys @ ys)
    src[usable] = coefficients
    return src, r2


def sampled_sensitivity(
    spec: CampaignSpec,
    rows: Sequence[dict[str, Any]],
    outputs: Sequence[str] = SENSITIVITY_OUTPUTS,
) -> list[dict[str, Any]]:
    """Standardised regression coefficients and Spearman rank correlations, per group.

    Numeric varied inputs are the regressors; non-numeric ones (and every ``for_each`` path) define the
    groups. Only succeeded members with a finite output enter a fit.

    Returns
    -------
    Rows ``{"material", [other group paths], "input", "output", "src", "spearman", "spearman_pvalue",
    "r2", "samples"}``.
    """
    from scipy.stats import spearmanr

    base_material = _base_material(spec)
    paths = spec.varied_paths()
    for_each = list(getattr(spec.design, "for_each", {}) or {})
    # A regressor has a number in every row; anything else (names, None for "not set") groups the rows.
    numeric = [p for p in paths if p not in for_each and rows and all(_number(r.get(p)) is not None for r in rows)]
    group_paths = [p for p in paths if p not in numeric]
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for row in sorted(rows, key=lambda r: r["member"]):
        if row.get("status") != "succeeded":
            continue
        groups.setdefault(tuple(_hashable(row.get(p)) for p in group_paths), []).append(row)
    table = []
    for key, members in groups.items():
        for output in outputs:
            usable = [r for r in members if _number(r.get(output)) is not None]
            x = np.array([[float(r[p]) for p in numeric] for r in usable], dtype=float).reshape(len(usable), -1)
            y = np.array([float(r[output]) for r in usable], dtype=float)
            fit = standardised_regression(x, y) if len(usable) else None
            for k, path in enumerate(numeric):
                rho = p_value = None
                if len(usable) >= 3 and np.ptp(x[:, k]) > 0 and np.ptp(y) > 0:
                    result = spearmanr(x[:, k], y)
                    rho, p_value = float(result.statistic), float(result.pvalue)
                entry: dict[str, Any] = {"material": _material_of(members[0], base_material)}
                for gpath, gvalue in zip(group_paths, key, strict=True):
                    if gpath != "net.material":
                        entry[gpath] = gvalue
                src = None if fit is None or not math.isfinite(fit[0][k]) else float(fit[0][k])
                entry.update(
                    input=path,
                    output=output,
                    src=src,
                    spearman=rho,
                    spearman_pvalue=p_value,
                    r2=None if fit is None else float(fit[1]),
                    samples=len(usable),
                )
                table.append(entry)
    return table


def sensitivity_table(
    spec: CampaignSpec,
    rows: Sequence[dict[str, Any]],
    outputs: Sequence[str] = SENSITIVITY_OUTPUTS,
) -> list[dict[str, Any]]:
    """The campaign's sensitivity table: ``D`` for one-at-a-time designs, SRC and Spearman otherwise.

    Campaigns of runs with a target also get the output ``captured`` as 0/1: its SRC is the standardised
    coefficient of a linear probability model and its Spearman correlation the rank (point-biserial)
    correlation of capture with each input.
    """
    if outputs is SENSITIVITY_OUTPUTS and any(isinstance(r.get("captured"), bool) for r in rows):
        rows = [{**r, "captured": float(r["captured"])} if isinstance(r.get("captured"), bool) else r for r in rows]
        outputs = (*outputs, "captured")
    if isinstance(spec.design, OneAtATimeDesign):
        return one_at_a_time_sensitivity(spec, rows, outputs)
    return sampled_sensitivity(spec, rows, outputs)


def _hashable(value: Any) -> Any:
    if isinstance(value, dict):
        return tuple(sorted((k, _hashable(v)) for k, v in value.items()))
    if isinstance(value, list):
        return tuple(_hashable(v) for v in value)
    return value
