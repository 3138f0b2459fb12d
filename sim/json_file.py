"""Reading a JSON document a user gave as a file (``tethernet run``'s scenario, ``tethernet campaign``'s spec)."""

from __future__ import annotations

import json
from typing import Any


def read_json_file(path: str) -> Any:
    """The JSON document in the file ``path``.

    Raises ``ValueError`` naming the file and what is wrong with its content (not UTF-8 text, not JSON, nested
    deeper than the parser's recursion, a number beyond Python's digit limit), so that a command can print
    one line for it; ``OSError`` (the file cannot be read) passes through."""
    with open(path, "rb") as handle:
        content = handle.read()
    try:
        text = content.decode("utf-8")
    except UnicodeDecodeError as error:
        raise ValueError(f"{path} is not UTF-8 text: {error}") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as error:
        raise ValueError(f"{path} is not JSON: {error}") from None
    except RecursionError:
        raise ValueError(f"{path} is nested too deeply to be read as JSON") from None
    except ValueError as error:  # an integer literal longer than int() takes
        raise ValueError(f"{path} cannot be read as JSON: {error}") from None
