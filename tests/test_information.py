"""Every table says what each controller sees: its state, its wind, its deck preview and
what its design knows (the lags, integral action)."""

from __future__ import annotations

import pandas as pd
import pytest

from carrier_landing.campaign.compare import compare
from carrier_landing.config import named_scenario, with_overrides
from carrier_landing.simulation.loop import information
from carrier_landing.simulation.setup import build_run


@pytest.mark.parametrize(
    ("controller", "expected"),
    [
        ("capf-improved", ("measured", "air-data", "predicted", 0.16, False, False)),
        ("mppi", ("measured", "air-data", "predicted", 0.16, False, False)),
        ("lqr", ("measured", "air-data", "predicted", 1.0, True, True)),
        ("acls-pid", ("measured", "none", "predicted", 0.02, True, True)),  # reads no wind
        ("oracle", ("true", "true", "true", 0.32, False, False)),
    ],
)
def test_each_controller_declares_what_it_sees(controller, expected):
    info = information(build_run(named_scenario("realistic"), 1, controller))
    state, wind, deck, preview, lags, integral = expected
    assert (info["state"], info["wind"], info["deck"]) == (state, wind, deck)
    assert info["preview_s"] == pytest.approx(preview)
    assert (info["actuator_model"], info["integral"]) == (lags, integral)


def test_the_shared_estimator_and_an_undeclared_controller_are_said_so():
    kalman = with_overrides(named_scenario("realistic"), {"estimator.kind": "kalman"})
    assert information(build_run(kalman, 1, "capf-improved"))["state"] == "estimated"

    class Plain:  # a user's controller that declares nothing
        horizon, info_names = 3, ()

        def __init__(self, setup):
            self.u = setup.trim.control()

        def reset(self, initial_control):
            pass

        def step(self, observation):
            return self.u, {}

    info = information(build_run(named_scenario("paper"), 1, Plain))
    assert (info["state"], info["wind"], info["preview_s"]) == ("measured", "true", 0.06)
    assert info["actuator_model"] is None and info["integral"] is None


def test_the_table_shows_it_per_cell():
    row = {"scenario": "realistic", "controller": "lqr", "wind": "light", "run": 0,
           "status": "landed", "landing_error_m": 0.1, "rmse_m": 0.1, "sees_state": "measured",
           "sees_wind": "air-data", "sees_preview_s": 1.0, "sees_actuator_model": True,
           "sees_integral": True}  # fmt: skip
    cell = compare(pd.DataFrame([row])).iloc[0]
    assert cell["sees"] == (
        "measured state · air-data wind · 1 s preview · lags modelled · integral"
    )
    acls = {**row, "controller": "acls-pid", "sees_wind": "none", "sees_preview_s": 0.02,
            "sees_deck": "predicted", "sees_integral": True}  # fmt: skip
    bound = {**row, "controller": "lqr-bound", "sees_state": "true", "sees_wind": "true",
             "sees_deck": "true", "sees_integral": True}  # fmt: skip
    cells = compare(pd.DataFrame([acls, bound]), reference="acls-pid").set_index("controller")
    assert cells.loc["acls-pid", "sees"] == (
        "measured state · no wind · 0.02 s of predicted deck · lags modelled · integral"
    )
    assert cells.loc["lqr-bound", "sees"] == (
        "true state · true wind · 1 s of true deck · lags modelled · integral"
    )


def test_an_lqr_without_its_lag_model_says_so():
    plain = with_overrides(named_scenario("realistic"), {"controller.lqr.actuator_model": False})
    assert information(build_run(plain, 1, "lqr"))["actuator_model"] is False
    assert information(build_run(named_scenario("realistic"), 1, "lqr"))["actuator_model"]
