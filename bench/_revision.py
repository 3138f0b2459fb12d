"""An older revision's ``sim/`` beside the current one, for benchmarks that compare the two in fresh
processes (bench/ancf.py, bench/lanes.py)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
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
