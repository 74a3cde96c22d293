"""Checks the linear baselines (``acls-pid``, ``lqr``, ``lqr-bound``) share: their
configuration section mirrors the design spec, each lands a short light-wind approach, and
an LQ problem with a known disturbance solved by batch least squares (``test_acls.py``,
``test_lqr.py``, ``test_lqr_bound.py``)."""

from __future__ import annotations

import numpy as np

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


def batch_first_move(design, x0: np.ndarray, disturbances: np.ndarray) -> np.ndarray:
    """The first move of ``min sum_{k<T} (x'Qx + u'Ru + 2x'Nu) + x_T' P x_T`` subject to
    ``x_{k+1} = A x_k + B u_k + e_k`` (``disturbances``: the ``T`` vectors ``e_k``), the
    states stacked and the quadratic solved in one linear system: an answer that owes
    nothing to the Riccati recursion or to the preview gains."""
    a, b, q, r, n, p = design.a, design.b, design.q, design.r, design.n, design.p
    nx, nu, horizon = a.shape[0], b.shape[1], disturbances.shape[0]
    # x_k = A^k x0 + sum_{i<k} A^{k-1-i} (B u_i + e_i)
    phi = [np.eye(nx)]
    for _ in range(horizon):
        phi.append(a @ phi[-1])
    gamma = np.zeros((horizon + 1, nx, horizon * nu))
    offset = np.zeros((horizon + 1, nx))
    for k in range(1, horizon + 1):
        gamma[k] = a @ gamma[k - 1]
        gamma[k][:, (k - 1) * nu : k * nu] += b
        offset[k] = a @ offset[k - 1] + disturbances[k - 1]
    h = np.zeros((horizon * nu, horizon * nu))
    f = np.zeros(horizon * nu)
    for k in range(horizon + 1):
        weight = p if k == horizon else q
        free = phi[k] @ x0 + offset[k]
        h += gamma[k].T @ weight @ gamma[k]
        f += gamma[k].T @ weight @ free
        if k < horizon:
            sel = np.zeros((nu, horizon * nu))
            sel[:, k * nu : (k + 1) * nu] = np.eye(nu)
            h += sel.T @ r @ sel + gamma[k].T @ n @ sel + sel.T @ n.T @ gamma[k]
            f += sel.T @ n.T @ free
    return np.linalg.solve(h, -f)[:nu]
