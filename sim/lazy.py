"""Names a package exports from submodules that are imported on first use (PEP 562 module ``__getattr__``).

The entry points that run simulations import the compiled kernels, and with them numba and scipy.integrate
(0.6-1.3 s on this project's 2-core machine); programs that only validate scenarios or read stored results
(the service's ``tethernet keys``, ``db`` and ``campaign --server`` commands) do not need them. A language
feature, a dozen lines: no dependency for it.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable


def lazy_exports(namespace: dict, exports: dict[str, str]) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for the package whose ``globals()`` is ``namespace``, where ``exports`` maps
    each lazily exported name to the module that defines it. The first use imports the module and keeps the
    value in the package's namespace."""
    package = namespace["__name__"]

    def __getattr__(name: str) -> object:
        if name not in exports:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(exports[name]), name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(exports))

    return __getattr__, __dir__
