"""``make bench``: run every benchmark module under bench/ and print one JSON document.

    python -m bench                # all
    python -m bench simulation     # one or more by name
"""

from __future__ import annotations

import importlib
import json
import pkgutil
import sys
import traceback
from pathlib import Path


def main(argv: list[str]) -> int:
    names = argv or sorted(
        info.name for info in pkgutil.iter_modules([str(Path(__file__).parent)]) if not info.name.startswith("_")
    )
    report: dict[str, object] = {}
    failed = False
    for name in names:
        try:
            module = importlib.import_module(f"bench.{name}")
            report[name] = module.main()
        except Exception as error:  # a broken benchmark is reported, the others still run
            failed = True
            report[name] = {"error": f"{type(error).__name__}: {error}", "traceback": traceback.format_exc()}
    print(json.dumps(report, indent=2))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
