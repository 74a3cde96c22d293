"""Deck-motion compensation as in an ACLS: the reference's deck term is
phased in over the last seconds before touchdown, with the weight known in closed form."""

from __future__ import annotations

import numpy as np
import pytest

import carrier_landing as cl
from carrier_landing.config import with_overrides
from carrier_landing.guidance.deck_compensation import (
    DeckCompensation,
    compensation_weights,
    smooth_step,
)


def test_smooth_step_values():
    s = np.array([-1.0, 0.0, 0.25, 0.5, 0.75, 1.0, 2.0])
    expected = [0.0, 0.0, 0.15625, 0.5, 0.84375, 1.0, 1.0]  # s^2 (3 - 2 s)
    np.testing.assert_allclose(smooth_step(s), expected, rtol=1e-15)


def test_weights_follow_the_time_to_go():
    acls = DeckCompensation("acls", 0.0, 12.5, 3.0)
    # 500 m out at 25 m/s: 20 s to go, nothing yet over a 2 s horizon.
    np.testing.assert_array_equal(compensation_weights(acls, -500.0, 25.0, 0.1, 20), 0.0)
    # 11 s to go: halfway through the blend (12.5 - 11) / 3 = 0.5 -> 0.5 now.
    w = compensation_weights(acls, -275.0, 25.0, 0.5, 4)
    t_go = 11.0 - 0.5 * np.arange(5)
    np.testing.assert_allclose(w, smooth_step((12.5 - t_go) / 3.0), rtol=1e-12)
    assert w[0] == pytest.approx(0.5)
    # 5 s to go: full compensation over the horizon.
    np.testing.assert_array_equal(compensation_weights(acls, -125.0, 25.0, 0.1, 10), 1.0)
    always = DeckCompensation("always", 0.0, 12.5, 3.0)
    np.testing.assert_array_equal(compensation_weights(always, -2500.0, 25.0, 0.1, 5), 1.0)


class Recorder:
    horizon = 4
    info_names = ()

    def __init__(self, setup):
        self.trim = np.array([setup.trim.delta_e, setup.trim.delta_t])
        self.seen = []

    def reset(self, initial_control):
        pass

    def step(self, observation):
        self.seen.append(observation)
        return self.trim.copy(), {}


def _flight(mode):
    scenario = with_overrides(
        cl.load_scenario(None),
        {
            "environment.wind.scale": "moderate",
            "environment.wind.turbulence": "off",
            "environment.airwake.enabled": False,
            "initial_x_m": -1500.0,
            "guidance.deck_compensation": mode,
        },
    )
    run = cl.build_run(scenario, 5, Recorder)
    data = cl.fly(run).data
    return run.controller.seen, data


def test_the_controller_sees_the_deck_only_near_the_ship():
    seen, data = _flight("acls")
    raw = data["deck_pred_now_m"].to_numpy()[: len(seen)]
    given = np.array([o.deck_prediction_m[0] for o in seen])
    x = np.array([o.state[0] for o in seen])
    assert np.abs(raw).max() > 0.1  # the deck heaves
    # Time to go from the measured state, as the schedule computes it.
    t_go = np.array([(0.0 - o.state[0]) / cl_x_dot(o.state) for o in seen])
    far, near = t_go >= 12.5, t_go <= 9.5
    assert far.sum() > 100 and near.sum() > 100
    np.testing.assert_array_equal(given[far], 0.0)
    np.testing.assert_allclose(given[near], raw[near], rtol=0, atol=0)
    mid = ~far & ~near
    w = smooth_step((12.5 - t_go[mid]) / 3.0)
    np.testing.assert_allclose(given[mid], w * raw[mid], rtol=1e-12, atol=1e-15)
    assert x[far].max() < x[near].min()


def cl_x_dot(state):
    from carrier_landing.aircraft.model import inertial_velocity

    return inertial_velocity(state)[0]


def test_always_is_the_paper_reading():
    seen, data = _flight("always")
    given = np.array([o.deck_prediction_m for o in seen])
    assert np.abs(given[:, 0]).max() > 0.1
    np.testing.assert_array_equal(given[:, 0], data["deck_pred_now_m"].to_numpy()[: len(seen)])
    np.testing.assert_array_equal(given[:, -1], data["deck_pred_horizon_m"].to_numpy()[: len(seen)])
