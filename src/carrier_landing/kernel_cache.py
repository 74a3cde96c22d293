"""Where Numba caches the package's kernels: a directory named by a digest of the package.

Numba's cache (``cache=True``) checks only the modification stamp of a kernel's own file:
after an edit of another file that the kernel calls into (a model helper, a cost term) it
would load the machine code compiled before the edit. Every kernel of the package takes
:func:`njit` from this module instead of Numba's, which decorates it while Numba's public
``NUMBA_CACHE_DIR`` setting (``numba.config.CACHE_DIR``) names :func:`cache_dir`: a folder
of its own for each content of the package's source, under ``$NUMBA_CACHE_DIR`` if the
user set one, else under the user's cache folder. An edit of any file a kernel may depend
on gives a new folder, so no kernel can load code compiled from other sources; the setting
is put back after each decoration, so other Numba users in the process are not affected.

Processes that fill one cache at once can still corrupt it (Numba's index file is written
without a lock, numba/numba#4807): a campaign therefore flies the first steps of each of
its settings in the client before any worker starts (``simulation.loop.warm_up``), so that
the workers only read the cache; the test suite gives each pytest-xdist worker its own
``NUMBA_CACHE_DIR``.
"""

from __future__ import annotations

import functools
import hashlib
import os
from pathlib import Path

import numba

__all__ = ["cache_dir", "compiled_as", "njit", "source_digest"]

_PACKAGE = Path(__file__).resolve().parent
# Parts of the package that no kernel imports (the import-linter contracts of
# ``pyproject.toml`` keep the physics and the loop's kernels from importing them): an edit
# there compiles nothing again.
_WITHOUT_KERNELS = ("cli", "config", "campaign", "plots", "gym.py", "output.py",
                    "example_config.py")  # fmt: skip


@functools.cache
def source_digest(package: Path = _PACKAGE) -> str:
    """A digest of the contents of the package's Python files that kernels may depend on
    (with their paths)."""
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        relative = path.relative_to(package)
        if relative.parts[0] in _WITHOUT_KERNELS:
            continue
        digest.update(relative.as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def cache_dir() -> str:
    """The folder of this package's compiled kernels (module docstring)."""
    base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "carrier_landing"
    )
    return os.path.join(base, f"kernels-{source_digest()}")


def njit(*args, **options):
    """``numba.njit`` whose ``cache=True`` caches in :func:`cache_dir` (module docstring);
    used as ``@njit`` or ``@njit(**options)``."""
    if args and callable(args[0]):
        return _decorate(args[0], options)

    def decorator(function):
        return _decorate(function, options)

    return decorator


def _decorate(function, options):
    if not options.get("cache"):
        return numba.njit(**options)(function)
    previous = numba.config.CACHE_DIR
    numba.config.CACHE_DIR = cache_dir()
    try:
        return numba.njit(**options)(function)
    finally:
        numba.config.CACHE_DIR = previous


def compiled_as(function, name: str, doc: str, **options):
    """A cached kernel of ``function`` (one made by a factory, say the same algorithm with
    another inner loop) under a name of its own: Numba's cache keys a kernel by its
    function's name and line, which every function a factory makes shares."""
    function.__name__ = function.__qualname__ = name
    function.__doc__ = doc
    return njit(cache=True, **options)(function)
