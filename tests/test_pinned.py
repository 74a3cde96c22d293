"""Refactors keep results: the built-in controllers fly the pinned runs as before.

``tests/data/pinned_summaries.json`` is written by ``tools/pin_summaries.py``. A change that
moves results by round-off or new random draws is re-pinned after the paired equivalence
check of ``tools/equivalence.py`` accepts it (``docs/performance.md``). This is a
regression snapshot, an extra beside the known-answer tests: it catches a refactor that
changes what is flown (stream order, a re-typed equation, a moved step), which the
known-answer tests need not.
Floats agree to round-off (1e-9 relative); statuses and counts exactly.

Fields that a pin may predate (``invalid_controls``, ``saturated_controls`` and
``error``) are checked for their values in a nominal run (0, 0, ""); ``loads``
is then left to its own tests. The current pin holds them all and compares them too.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
from pin_summaries import PINNED, PINS, pinned_entry  # noqa: E402

EXPECTED = json.loads(PINNED.read_text())
ADDED = {"invalid_controls": 0, "saturated_controls": 0, "error": "", "scenario": "paper"}
NEW = ("loads", "information")  # added since the pin; tested in test_loads.py, test_information.py


def _compare(actual, expected, path=""):
    if isinstance(expected, dict):
        assert set(actual) == set(expected), f"{path}: keys differ"
        for key in expected:
            _compare(actual[key], expected[key], f"{path}.{key}")
    elif isinstance(expected, float) and isinstance(actual, float):
        assert math.isclose(actual, expected, rel_tol=1e-9, abs_tol=1e-12), (
            f"{path}: {actual!r} != {expected!r}"
        )
    else:
        assert actual == expected, f"{path}: {actual!r} != {expected!r}"


@pytest.mark.parametrize(("controller", "wind"), PINS)
def test_pinned_summary(controller, wind):
    actual = json.loads(json.dumps(pinned_entry(controller, wind)))
    expected = EXPECTED[f"{controller}/{wind}"]
    for field, nominal in ADDED.items():
        assert actual[field] == nominal, field
        if field not in expected:
            actual.pop(field)
    for field in NEW:
        if field not in expected:
            actual.pop(field)
    _compare(actual, expected, f"{controller}/{wind}")
