"""The README's settings table lists every setting of app/core/config.py."""

from __future__ import annotations

from pathlib import Path

from app.core.config import Settings

README = Path(__file__).resolve().parents[2] / "README.md"


def test_every_setting_is_documented():
    text = README.read_text()
    rows = {line.split("|")[1].strip().strip("`") for line in text.splitlines() if line.startswith("| `TETHERNET_")}
    expected = {f"TETHERNET_{name.upper()}" for name in Settings.model_fields}
    assert rows == expected


def test_the_two_commands_and_a_first_request_are_there():
    text = README.read_text()
    for needle in ("make run", "make test", "curl", "POST http://127.0.0.1:8000/v1/simulations", "## Architecture"):
        assert needle in text
