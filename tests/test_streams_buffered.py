"""Normals drawn in blocks (``environment.streams.BufferedNormals``): the same numbers in
the same order as one ``standard_normal`` call per take, which the sensors rely on to keep
every seed's noise as it was.

Independent answer: a second generator of the same seed drawing one call per take.
"""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from carrier_landing.config import ScenarioConfig
from carrier_landing.environment.streams import BufferedNormals
from carrier_landing.simulation.sensors import Sensors
from carrier_landing.simulation.setup import build_run


@pytest.mark.parametrize("block", [1, 7, 64, 4096])
def test_takes_are_the_normals_of_one_call_each(block):
    """Mixed sizes, across block boundaries and larger than a block; scalar takes too."""
    sizes = [1, 6, 2, 13, 1, 1, 70, 3, 0, 9] * 5
    buffered = BufferedNormals(np.random.default_rng(5), block=block)
    reference = np.random.default_rng(5)
    for i, n in enumerate(sizes):
        if n == 1 and i % 2:
            assert buffered.take_one() == reference.standard_normal()
        else:
            np.testing.assert_array_equal(buffered.take(n), reference.standard_normal(n))


def test_a_take_is_read_only_and_a_bad_block_is_refused():
    buffered = BufferedNormals(np.random.default_rng(1), block=8)
    with pytest.raises(ValueError):
        buffered.take(3)[0] = 1.0
    with pytest.raises(ValueError, match="block must be a positive number"):
        BufferedNormals(np.random.default_rng(1), block=0)


def test_an_unpickled_buffer_takes_read_only_and_goes_on_with_the_same_normals():
    buffered = BufferedNormals(np.random.default_rng(4), block=8)
    buffered.take(3)
    copy = pickle.loads(pickle.dumps(buffered))
    with pytest.raises(ValueError):
        copy.take(2)[0] = 1.0
    buffered.take(2)
    for n in (2, 9, 1):
        np.testing.assert_array_equal(copy.take(n), buffered.take(n))


def test_the_sensors_draw_what_one_call_per_measurement_drew():
    """A run's sensors over 300 steps (deck, state, wind in the loop's order, after the
    deck watched before the approach) against the same measurements with one generator
    call each, as the sensors drew them before they drew in blocks."""
    run = build_run(ScenarioConfig(), 3)
    s = run.sensors
    fresh = Sensors(np.random.default_rng(8), s.state_noise_std, s.deck_noise_std_m,
                    s.wind_noise_std_mps)  # fmt: skip
    rng = np.random.default_rng(8)
    heave = np.linspace(-1.0, 1.0, 50)
    np.testing.assert_array_equal(
        fresh.deck_series(heave), heave + rng.standard_normal(50) * s.deck_noise_std_m
    )
    state = run.initial_state
    for k in range(300):
        assert fresh.deck(0.1 * k) == 0.1 * k + s.deck_noise_std_m * rng.standard_normal()
        np.testing.assert_array_equal(
            fresh.state(state), state + 0.0 + 1.0 * s.state_noise_std * rng.standard_normal(6)
        )
        noise = s.wind_noise_std_mps * rng.standard_normal(2)
        assert fresh.sensed_wind(state, state, -10.0, 0.5) == (-10.0 + noise[0], 0.5 + noise[1])


def test_a_deck_series_after_other_measurements_continues_the_stream():
    """``deck_series`` takes the next normals after a deck and a state measurement (the
    setup calls it first, so only this order shows that it draws from the same blocks)."""
    s = build_run(ScenarioConfig(), 4).sensors
    fresh = Sensors(np.random.default_rng(9), s.state_noise_std, s.deck_noise_std_m,
                    s.wind_noise_std_mps)  # fmt: skip
    rng = np.random.default_rng(9)
    assert fresh.deck(0.5) == 0.5 + s.deck_noise_std_m * rng.standard_normal()
    state = np.zeros(6)
    np.testing.assert_array_equal(fresh.state(state), s.state_noise_std * rng.standard_normal(6))
    heave = np.linspace(0.0, 1.0, 20)
    np.testing.assert_array_equal(
        fresh.deck_series(heave), heave + rng.standard_normal(20) * s.deck_noise_std_m
    )
