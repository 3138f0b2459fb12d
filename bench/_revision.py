"""An older revision's ``sim/`` beside the current one, for benchmarks that compare the two in fresh
processes (bench/ancf.py, bench/lanes.py, bench/companions.py)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def export_sim(revision: str, folder: str) -> str | None:
    """Extract ``revision``'s ``sim/`` into ``folder``; the reason if git cannot (an exported tree, a shallow
    clone), else None."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", revision, "sim"], capture_output=True)
    if archive.returncode != 0:
        return f"git archive {revision} failed: {archive.stderr.decode(errors='replace').strip()}"
    subprocess.run(["tar", "-x", "-C", folder], input=archive.stdout, check=True)
    return None


def run_json(tree: Path, script: str, *arguments: str) -> dict:
    """The JSON that ``bench/<script>`` prints last, run in a fresh process importing ``sim`` from ``tree``."""
    environment = dict(os.environ, PYTHONPATH=str(tree))
    output = subprocess.run(
        [sys.executable, str(ROOT / "bench" / script), *arguments], env=environment, capture_output=True,
        text=True, check=True, cwd=tree,
    ).stdout
    return json.loads(output.strip().splitlines()[-1])


WARM_UP = "from sim.warmup import warm_up; warm_up(['ancf']); warm_up(['mass_spring'])"
"""Fills a tree's numba cache with the ANCF engine's kernels first: it compiles the environment's scalar
functions without LLVM's SLP vectoriser. Revisions before 4ff7bd2 left them SLP-compiled when the
mass-spring kernels compiled first, and ran those kernels about 1.2x slower (docs/simulation.md, "Compile
order"); this gives every revision its faster code."""


def warm_cache(tree: Path) -> None:
    """Compile ``tree``'s kernels into its numba cache (:data:`WARM_UP`) before any timed run. A tree
    without ``sim.warmup`` or that engine compiles in its first run instead."""
    environment = dict(os.environ, PYTHONPATH=str(tree))
    subprocess.run([sys.executable, "-c", WARM_UP], env=environment, cwd=tree, capture_output=True, timeout=1800)


def alternate(revision: str, repeats: int, script: str, *arguments: str, **report) -> tuple[dict, dict | None]:
    """``bench/<script> arguments`` run ``repeats`` times on ``revision``'s ``sim/`` and on the current one, in
    turn, each in a fresh process, after each tree's cache is warmed alike (:func:`warm_cache`). Returns
    (``report`` with the revision, the load averages before and after and, if git cannot export the
    revision, ``skipped``; the runs ``{"baseline": [...], "current": [...]}`` or None if skipped)."""
    report = {"baseline_revision": revision, **report, "load_average_before": os.getloadavg()[0]}
    with tempfile.TemporaryDirectory() as folder:
        skipped = export_sim(revision, folder)
        if skipped:
            report["skipped"] = skipped
            return report, None
        for tree in (Path(folder), ROOT):
            warm_cache(tree)
        runs: dict[str, list] = {"baseline": [], "current": []}
        for _ in range(repeats):
            runs["baseline"].append(run_json(Path(folder), script, *arguments))
            runs["current"].append(run_json(ROOT, script, *arguments))
    report["load_average_after"] = os.getloadavg()[0]
    return report, runs
