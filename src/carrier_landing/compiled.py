"""Calling a compiled kernel without Numba's dispatcher, for the calls made every step.

A call through a Numba dispatcher first works out the Numba type of every argument to pick
the compiled version: ~0.2 us per array, several microseconds per NamedTuple of parameters
(the environment's step, the plant's RK4 step and the CAPF kernel each take some). The
landing loop makes a few such calls per control step, so :func:`entry_point` resolves the
types once, when a run is built, and the loop calls the compiled function directly.

The direct call trusts its arguments: it must only be given values of the same Numba types
as the ones it was resolved with (arrays of the same dtype, dimension, layout and
writeability; NamedTuples of the same class and field types). Each use in the package
passes arrays it owns and parameters fixed for the run.
"""

from __future__ import annotations

import copy
from collections.abc import Callable

import numba
import numpy as np

__all__ = ["CompiledCalls", "entry_point"]


def entry_point(dispatcher, *args) -> Callable:
    """The compiled function of ``dispatcher`` for the Numba types of ``args``: compiled,
    or loaded from Numba's on-disk cache, now; nothing is run.

    Resolving the types takes ~0.35 ms a call (Numba's ``typeof`` of a NamedTuple of
    parameters is ~30 us), eight calls a landing; a second call with arguments of the same
    kinds (:func:`_kind`) returns the entry found the first time.

    Args:
        dispatcher: an ``@njit`` function.
        args: example arguments, of the types of every later call.

    Returns:
        A callable taking the same arguments as ``dispatcher``, without its type
        resolution (module docstring: only for arguments of those types).
    """
    try:
        key = (dispatcher, *map(_kind, args))
    except _NoKind:
        key = None
    found = _ENTRIES.get(key) if key is not None else None
    if found is None:
        found = dispatcher.compile(tuple(numba.typeof(a) for a in args))
        if key is not None:
            _ENTRIES[key] = found
    return found


# (dispatcher, kind of each argument) -> compiled entry, for this process.
_ENTRIES: dict[tuple, Callable] = {}
# NumPy's flag bits that enter an array's Numba type: C- and F-contiguous (its layout),
# aligned, writeable (numpy/_core/include/numpy/ndarraytypes.h: NPY_ARRAY_*).
_TYPED_FLAGS = 0x0001 | 0x0002 | 0x0100 | 0x0400
_SCALARS = (float, bool, np.float64, np.float32, np.int64, np.int32, np.bool_)


class _NoKind(Exception):
    """An argument whose Numba type :func:`_kind` does not pin down (typed each call)."""


def _kind(value):
    """What fixes the Numba type of ``value``: an array's dtype (with its byte order and a
    record's fields), dimension, layout, writeability and alignment; a tuple's class and
    the kinds of its items (a NamedTuple of parameters); a scalar's class (an int's range
    too: Numba types one beyond int64 as uint64, and refuses one beyond that). Anything
    else raises :class:`_NoKind`."""
    kind = type(value)
    if kind is np.ndarray:
        # The dtype itself: its equality covers byte order and a record's fields.
        return (kind, value.dtype, value.ndim, value.flags.num & _TYPED_FLAGS)
    if isinstance(value, tuple):
        return (kind, *map(_kind, value))
    if kind is int:
        if -(2**63) <= value < 2**63:
            return (kind, True)
        if 0 <= value < 2**64:
            return (kind, False)
        raise _NoKind  # Numba refuses it: typeof says so at every call
    if kind in _SCALARS:
        return kind
    raise _NoKind


class CompiledCalls:
    """A mixin for objects that keep entry points in attributes: the names listed in
    ``_compiled_calls`` are left out of a pickle (a compiled function cannot be pickled) and
    resolved again by the class's ``_resolve_calls()`` when the object is unpickled, so such
    an object pickles as it would without them; a deep copy shares them. Both an unpickled
    object and a deep copy take their attributes through ``_loaded(state)``, where a class
    brings the state of an earlier layout up to date or sets what a copy loses (read-only
    flags)."""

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
        (resolving them again took ~0.2 ms for the environment, copied at every preview of
        the oracle's truth preview)."""
        new = type(self).__new__(type(self))
        memo[id(self)] = new
        new.__dict__.update(new._loaded(copy.deepcopy(self.__getstate__(), memo)))
        for name in self._compiled_calls:
            if name in self.__dict__:
                new.__dict__[name] = self.__dict__[name]
        return new
