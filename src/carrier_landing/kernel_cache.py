"""Where Numba caches the package's kernels: a folder named by a digest of their sources.

Numba's cache (``cache=True``) checks only the modification stamp of a kernel's own file:
after an edit of another file that the kernel calls into (a model helper, a cost term) it
would load the machine code compiled before the edit. Every kernel of the package takes
:func:`njit` from this module instead of Numba's, which decorates it while Numba's public
``NUMBA_CACHE_DIR`` setting (``numba.config.CACHE_DIR``) names :func:`cache_dir`: a folder
named by a digest of the kernel's file and of every file of the package that it imports,
directly or through others (:func:`source_files`: a kernel can only call what its module
can reach by imports), under ``$NUMBA_CACHE_DIR`` if the user set one, else under the
user's cache folder. An edit of any of those files gives a new folder, so no kernel loads
code compiled from other sources, and an edit elsewhere (the command line, a controller's
Python shell, a test) compiles nothing again. The setting is put back after each
decoration, so other Numba users in the process are not affected.

Processes that fill one cache at once can still corrupt it (Numba's index file is written
without a lock, numba/numba#4807): a campaign therefore flies the first steps of each of
its settings in the client before any worker starts (``simulation.loop.warm_up``), so that
the workers only read the cache; the test suite gives each pytest-xdist worker its own
``NUMBA_CACHE_DIR``.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import os
from pathlib import Path

import numba

__all__ = ["cache_dir", "compiled_as", "njit", "source_files"]

_PACKAGE = Path(__file__).resolve().parent
_NAME = _PACKAGE.name


def _module_file(dotted: str) -> Path | None:
    """The file of the package's module ``dotted`` (``carrier_landing.a.b``), if any."""
    parts = dotted.split(".")[1:]
    module = _PACKAGE.joinpath(*parts).with_suffix(".py") if parts else None
    if module is not None and module.is_file():
        return module
    package = _PACKAGE.joinpath(*parts, "__init__.py")
    return package if package.is_file() else None


def _imports(nodes):
    """The import statements among ``nodes`` and their children, outside the body of
    ``if TYPE_CHECKING:`` (its ``else`` counts)."""
    for node in nodes:
        if isinstance(node, ast.Import | ast.ImportFrom):
            yield node
        elif isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            yield from _imports(node.orelse)
        else:
            yield from _imports(ast.iter_child_nodes(node))


def _absolute(node: ast.ImportFrom, path: Path) -> str | None:
    """The absolute module name of ``from ... import`` in the file ``path``."""
    if not node.level:
        return node.module
    try:
        parts = [_NAME, *path.relative_to(_PACKAGE).parent.parts]
    except ValueError:  # a relative import outside the package
        return None
    base = parts[: len(parts) - node.level + 1]
    return ".".join(base + ([node.module] if node.module else []))


@functools.cache
def _imported_files(path: Path) -> frozenset[Path]:
    """The package's modules whose names ``path`` imports, anywhere in it (a parent
    package's ``__init__`` runs too, but a kernel reaches only what it names)."""
    found = set()
    for node in _imports([ast.parse(path.read_text(), str(path))]):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif (module := _absolute(node, path)) is not None:
            # ``from m import a``: the submodule ``m.a`` if there is one, else ``m`` itself.
            names = [
                f"{module}.{a.name}" if _module_file(f"{module}.{a.name}") else module
                for a in node.names
            ]
        else:
            continue
        for dotted in names:
            file = _module_file(dotted) if dotted.split(".")[0] == _NAME else None
            if file is not None:
                found.add(file)
    return frozenset(found)


@functools.cache
def source_files(path: Path) -> tuple[Path, ...]:
    """``path`` and every file of the package it imports, directly or through others."""
    seen, todo = {path}, [path]
    while todo:
        for file in _imported_files(todo.pop()):
            if file not in seen:
                seen.add(file)
                todo.append(file)
    return tuple(sorted(seen))


@functools.cache
def _sources_digest(path: Path) -> str:
    """A digest of :func:`source_files` of ``path``, their paths and contents (read once a
    process: every kernel of a file shares it)."""
    digest = hashlib.sha256()
    for file in source_files(path):
        digest.update(str(file.relative_to(file.anchor)).encode())
        digest.update(file.read_bytes())
    return digest.hexdigest()[:16]


def cache_dir(path: str | Path) -> str:
    """The cache folder of the kernels defined in the file ``path`` (module docstring)."""
    base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), _NAME
    )
    return os.path.join(base, f"kernels-{_sources_digest(Path(path).resolve())}")


def njit(*args, **options):
    """``numba.njit`` whose ``cache=True`` caches in :func:`cache_dir` (module docstring);
    used as ``@njit`` or ``@njit(**options)``."""
    if args and callable(args[0]):
        return _decorate(args[0], options)

    def decorator(function):
        return _decorate(function, options)

    return decorator


def _decorate(function, options):
    source = function.__code__.co_filename
    if not options.get("cache") or not os.path.isfile(source):
        # Without a source file (an interactive session) Numba itself declines to cache.
        return numba.njit(**options)(function)
    previous = numba.config.CACHE_DIR
    numba.config.CACHE_DIR = cache_dir(source)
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
