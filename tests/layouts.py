"""What a pickle of an earlier layout gives: an object loaded from its state with some
attributes taken away (for the tests that such pickles still load and step)."""

from __future__ import annotations

import copy


def loaded_without(obj, *names):
    """A new object of ``obj``'s class loaded (``__setstate__``) from a copy of its state
    without ``names``."""
    state = obj.__getstate__()
    for name in names:
        del state[name]
    old = type(obj).__new__(type(obj))
    old.__setstate__(copy.deepcopy(state))
    return old
