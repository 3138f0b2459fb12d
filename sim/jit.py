"""numba's ``njit`` for this package's kernels, with numba's on-disk cache kept per version of the package's
source, so that a kernel never runs compiled code of an older version of the functions it calls.

numba keys a cached function by its own source file alone, while the compiled function holds the code of every
function it calls: change a callee in another module (``sim.capture.coupling``, called by the mass-spring
kernel) and the caller's cache still holds, and runs, the old callee ("Cache invalidation fails to recognize
changes in functions defined in a different file", numba's documentation; numba issue 1833). A checkout
updated in place, or a developer's edit, would then give numbers from code that is no longer there. Here the
cache directory is named after a digest of every ``.py`` file of the package, so any change starts a fresh
cache (a full compile, about a minute) and a cache is only ever read by the source that wrote it.

Where: ``$NUMBA_CACHE_DIR/tethernet-<digest>`` if ``NUMBA_CACHE_DIR`` is set (the service's image warms
it at build time, ``python -m sim.warmup``), else ``sim/__pycache__/numba/tethernet-<digest>`` beside the
sources when that is writable, else ``~/.cache/tethernet/numba/tethernet-<digest>``. Caches of older sources
beside it are removed, but the newest ``KEEP`` of them (another checkout may share the directory).

Every module of ``sim`` with compiled functions imports ``njit`` from here, so that the cache directory is
set before the first one is decorated (numba reads it when a function with ``cache=True`` is defined).
"""

from __future__ import annotations

import hashlib
import os
import shutil
from pathlib import Path

import numba
from numba import njit

__all__ = ["cache_directory", "cache_is_empty", "njit", "source_digest"]

PACKAGE = Path(__file__).resolve().parent

PREFIX = "tethernet-"

KEEP = 2
"""Caches of other source versions kept beside the current one [-]."""


def source_digest(root: Path = PACKAGE) -> str:
    """Digest of the path and content of every ``.py`` file under ``root``: 16 hex digits."""
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()[:16]


def _writable(directory: Path) -> bool:
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    return os.access(directory, os.W_OK)


def _base() -> Path:
    configured = os.environ.get("NUMBA_CACHE_DIR")
    if configured:
        return Path(configured)
    beside = PACKAGE / "__pycache__" / "numba"
    if _writable(beside):
        return beside
    return Path.home() / ".cache" / "tethernet" / "numba"


def cache_directory(digest: str | None = None, base: Path | None = None) -> Path:
    """Where numba keeps this source version's compiled kernels (see the module's docstring)."""
    return (base or _base()) / f"{PREFIX}{digest or source_digest()}"


def cache_is_empty() -> bool:
    """Whether this source version's cache holds no compiled function yet (numba's index files, ``*.nbi``):
    a first start on this machine, or after a change of the sources."""
    return next(Path(numba.config.CACHE_DIR).rglob("*.nbi"), None) is None


def _prune(current: Path) -> None:
    """Remove the caches of other source versions beside ``current``, but the newest ``KEEP``."""
    try:
        others = [path for path in current.parent.glob(f"{PREFIX}*") if path != current and path.is_dir()]
        others.sort(key=lambda path: path.stat().st_mtime, reverse=True)
    except OSError:
        return
    for path in others[KEEP:]:
        shutil.rmtree(path, ignore_errors=True)  # another process may be removing it too


def _use_keyed_cache() -> None:
    current = cache_directory()
    numba.config.CACHE_DIR = str(current)
    _prune(current)


_use_keyed_cache()
