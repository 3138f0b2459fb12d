"""A file that is not a JSON document, given to ``tethernet run`` or ``tethernet campaign``, is refused in one
line naming the file and what is wrong with it (exit 2), never a traceback (an audit's findings: a non-UTF-8
file, deep nesting and a number too long for ``int()`` each raised through both commands)."""

from __future__ import annotations

import json

import pytest

from tethernet.cli import main

CONTENTS = {
    "not UTF-8": (b"\xff\xfe{}", "is not UTF-8 text"),
    "nested too deeply": (b"[" * 100_000, "is nested too deeply to be read as JSON"),
    "an integer too long": (b'{"net": {"knots_per_side": ' + b"1" * 5000 + b"}}", "cannot be read as JSON"),
    "truncated": (b'{"net": {', "is not JSON"),
}


@pytest.mark.parametrize("command", ["run", "campaign"])
@pytest.mark.parametrize("name", list(CONTENTS))
def test_a_file_that_is_not_a_json_document_is_refused_in_one_line(tmp_path, capsys, command, name):
    content, words = CONTENTS[name]
    path = tmp_path / "input.json"
    path.write_bytes(content)
    extra = ["--out", str(tmp_path / "out"), "--workers", "1"] if command == "campaign" else []
    assert main([command, str(path), "--quiet", *extra]) == 2
    err = capsys.readouterr().err
    assert f"error: {path} {words}" in err and "Traceback" not in err, err[:500]
    assert not (tmp_path / "out").exists()


def test_a_set_value_nested_too_deeply_is_refused_at_its_path(capsys):
    assert main(["run", "--set", "approach.net_gun_offset=" + "[" * 100_000, "--quiet"]) == 2
    assert "--set approach.net_gun_offset: the value is nested too deeply" in capsys.readouterr().err


def test_a_campaign_whose_design_cannot_be_drawn_is_refused_at_its_field(tmp_path, capsys):
    """An audit's finding: a Latin hypercube over [-1e308, 1e308] of an integer path raised OverflowError."""
    path = tmp_path / "lhs.json"
    path.write_text(json.dumps({"name": "x", "design": {"kind": "latin_hypercube", "samples": 2,
                                                        "ranges": {"net.knots_per_side": [-1e308, 1e308]}}}))
    assert main(["campaign", str(path), "--out", str(tmp_path / "out"), "--workers", "1", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "error: design.ranges.net.knots_per_side: cannot be sampled" in err and "2 to 41" in err, err[:500]
    assert not (tmp_path / "out").exists()
