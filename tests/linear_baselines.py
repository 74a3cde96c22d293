"""Checks the two linear baselines (``acls-pid``, ``lqr``) share: their configuration
section mirrors the design spec, and each lands a short light-wind approach
(``test_acls.py``, ``test_lqr.py``)."""

from __future__ import annotations

import carrier_landing as cl
from carrier_landing.config import ControllerConfig, named_scenario, with_overrides


def assert_config_is_the_spec(config_class, spec_class, section: str) -> None:
    """``[controller.<section>]`` has exactly the design's fields, with the same defaults,
    and ``ControllerConfig`` carries it."""
    assert tuple(config_class.model_fields) == spec_class._fields
    assert tuple(getattr(config_class(), name) for name in spec_class._fields) == spec_class()
    assert isinstance(getattr(ControllerConfig(), section), config_class)


def short_approach_summary(scenario: str, controller: str) -> dict:
    """The summary of a 300 m light-wind approach, asserted landed within 0.1 m and
    without a hard-constraint violation."""
    short = with_overrides(named_scenario(scenario), {"environment.wind.scale": "light",
                                                      "initial_x_m": -300.0})  # fmt: skip
    summary = cl.simulate(short, controller=controller, seed=1).summary
    assert summary["status"] == "landed"
    assert summary["landing_error_m"] < 0.1
    assert summary["hard_constraint_violation"] == 0.0
    return summary
