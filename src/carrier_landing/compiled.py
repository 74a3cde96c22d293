"""Calling a compiled kernel without Numba's dispatcher, for the calls made every step.

A call through a Numba dispatcher first works out the Numba type of every argument to pick
the compiled version, which costs most for NamedTuples of parameters (the environment's
step, the plant's RK4 step and the CAPF kernel each take some). The
landing loop makes a few such calls per control step, so :func:`entry_point` resolves the
types once, when a run is built, and the loop calls the compiled function directly
(``benchmarks/bench_entry_points.py`` measures what that buys a landing).

The direct call trusts its arguments: it must only be given values of the same Numba types
as the ones it was resolved with (arrays of the same dtype, dimension, layout and
writeability; NamedTuples of the same class and field types). Each use in the package
passes arrays it owns and parameters fixed for the run.
"""

from __future__ import annotations

import copy
from collections.abc import Callable

import numba

__all__ = ["CompiledCalls", "entry_point"]


def entry_point(dispatcher, *args) -> Callable:
    """The compiled function of ``dispatcher`` for the Numba types of ``args``: compiled,
    or loaded from Numba's on-disk cache, now; nothing is run.

    Args:
        dispatcher: an ``@njit`` function.
        args: example arguments, of the types of every later call.

    Returns:
        A callable taking the same arguments as ``dispatcher``, without its type
        resolution (module docstring: only for arguments of those types).
    """
    return dispatcher.compile(tuple(numba.typeof(a) for a in args))


class CompiledCalls:
    """A mixin for objects that keep entry points in attributes: the names listed in
    ``_compiled_calls`` are left out of a pickle (a compiled function cannot be pickled) and
    resolved again by the class's ``_resolve_calls()`` when the object is unpickled; a deep
    copy shares them. Both an unpickled object and a deep copy take their attributes through
    ``_loaded(state)``, where a class sets what a copy loses (read-only flags)."""

    _compiled_calls: tuple[str, ...] = ()

    def _resolve_calls(self) -> None:
        """Set the attributes named in ``_compiled_calls`` (each class defines how; its
        ``__init__`` calls it too)."""
        raise NotImplementedError(f"{type(self).__name__} must define _resolve_calls")

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        for name in self._compiled_calls:
            state.pop(name, None)
        return state

    def _loaded(self, state: dict) -> dict:
        """The attributes to take from an unpickled or deep-copied ``state`` (a new dict
        where a class changes them; by default ``state`` as it is)."""
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(self._loaded(state))
        self._resolve_calls()

    def __deepcopy__(self, memo: dict):
        """A deep copy keeps the entry points, which depend only on types the copy shares
        (the oracle's truth preview copies the environment at every step)."""
        new = type(self).__new__(type(self))
        memo[id(self)] = new
        new.__dict__.update(new._loaded(copy.deepcopy(self.__getstate__(), memo)))
        for name in self._compiled_calls:
            if name in self.__dict__:
                new.__dict__[name] = self.__dict__[name]
        return new
