"""The factorial split of a gap (carrier_landing.campaign.factorial) against answers known
in closed form: additive factors get their own terms, a pure two-factor interaction is
shared equally, the parts always add up to the gap, and main effects are Box, Hunter &
Hunter's contrasts."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from carrier_landing.campaign.factorial import cells, main_effects, shapley_parts

FACTORS = ("a", "b", "c")


def test_cells_are_every_subset():
    all_cells = cells(FACTORS)
    assert len(all_cells) == 8 and len(set(all_cells)) == 8
    assert all_cells[0] == frozenset() and all_cells[-1] == frozenset(FACTORS)
    with pytest.raises(ValueError, match="distinct"):
        cells(("a", "a"))


def test_additive_factors_get_their_own_gains():
    gain = {"a": 3.0, "b": 0.5, "c": -1.0}  # switching c on makes it worse
    values = {s: np.array([10.0 - sum(gain[f] for f in s)]) for s in cells(FACTORS)}
    for split in (shapley_parts(values, FACTORS), main_effects(values, FACTORS)):
        for f in FACTORS:
            assert split[f] == pytest.approx([gain[f]])


def test_a_pure_interaction_is_shared_equally():
    # only a and b together gain 4; either alone gains nothing
    values = {s: np.array([10.0 - 4.0 * ({"a", "b"} <= s)]) for s in cells(FACTORS)}
    parts = shapley_parts(values, FACTORS)
    assert parts["a"] == pytest.approx([2.0]) and parts["b"] == pytest.approx([2.0])
    assert parts["c"] == pytest.approx([0.0])
    # the main effect of a: the mean of y(S) - y(S + a) over S = {}, {b}, {c}, {b, c}
    assert main_effects(values, FACTORS)["a"] == pytest.approx([(0 + 4 + 0 + 4) / 4])


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-100, 100), min_size=8, max_size=8))
def test_the_parts_add_up_to_the_gap(ys):
    values = {s: np.array([y, 2 * y]) for s, y in zip(cells(FACTORS), ys, strict=True)}
    parts = shapley_parts(values, FACTORS)
    gap = values[frozenset()] - values[frozenset(FACTORS)]
    np.testing.assert_allclose(sum(parts.values()), gap, atol=1e-9)


def test_a_missing_cell_or_unequal_runs_is_refused():
    values = {s: np.zeros(3) for s in cells(FACTORS)}
    del values[frozenset({"a"})]
    with pytest.raises(ValueError, match="missing"):
        shapley_parts(values, FACTORS)
    values = {s: np.zeros(3) for s in cells(FACTORS)}
    values[frozenset()] = np.zeros(4)
    with pytest.raises(ValueError, match="same runs"):
        main_effects(values, FACTORS)
