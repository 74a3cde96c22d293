"""``nmpc-sqp``: the gradient NMPC as a condensed sequential quadratic program, fast enough for
long horizons and for Monte Carlo (``docs/control.md``, "The condensed SQP").

The same NMPC problem as ``nmpc-ipopt`` (:mod:`carrier_landing.control.gradient.nmpc`: the
one model through :func:`~carrier_landing.aircraft.integrate.rk4_tuple`, the stage cost and
state margins of :mod:`carrier_landing.control.problem`, ``H`` steps, ``H_c`` moves, the
last held), in **single shooting**: the only decision variables are the ``2 H_c`` moves
``U``; the states are the rollout ``X_{t+1} = RK4(X_t, U_t)`` from the measured state,
symbolic in ``U``. CasADi differentiates the rolled-out cost ``J(U)`` and margins ``g(U)``
exactly (one function returns ``J``, its gradient, ``g``, the Jacobian of ``g`` and of each
stage, and each stage cost's Hessian).

Each iteration solves the dense QP (Nocedal & Wright, *Numerical Optimization*, 2006,
ch. 18)::

    min_{dU, s}  1/2 dU' H dU + grad J' dU + rho_1 s + 1/2 rho_2 s^2
    s.t.         U + dU within the input box (Eq. 13),
                 the increments of U + dU within the step limits (Eq. 14),
                 g + (dg/dU) dU <= s,  s >= 0       (the state margins, Eqs. 15-21)

with ``H`` the cost's curvature through the stages, ``sum_t S_t' L_t S_t`` (``L_t``: the
exact Hessian of stage ``t``'s cost in its state, move and previous move; ``S_t``: their
exact sensitivity to ``U``; the dynamics' own second derivatives left out, a generalised
Gauss-Newton model), its eigenvalues clipped from below at ``eps`` times the largest, and
one shared slack ``s`` (so that a linearisation that no ``dU`` satisfies still has a
solution; with ``rho_1`` above the margins' multipliers the slack is zero whenever the
linearised margins can hold, an exact penalty). The QP is dense and small (``2 H_c + 1``
variables); CasADi's ``daqp`` (Arnström, Bemporad & Axehill, IEEE TAC 67, 2022; a dual
active-set solver for dense QPs) solves it, or ``qpoases``.

* ``sqp_iterations = 1`` (the default) is the **real-time iteration** (Diehl, Bock &
  Schlöder, SIAM J. Control Optim. 43, 2005): one QP per control step from the previous
  plan shifted by a step, the iterate refined over the steps that follow. Single shooting
  keeps the plan dynamically consistent at every iterate, so no shooting residual builds up
  at long horizons.
* ``sqp_iterations > 1`` iterates to ``step_tolerance`` (the largest move change), a full
  SQP solve per step.

A QP the solver cannot solve, or a non-finite iterate, never stops a run: the iterate of
the last QP that solved is kept, or, if none did this step, the next move of the previous
plan is applied and ``fallback`` flagged, as for ``nmpc-ipopt``. The step's ``info``
reports the cost and the largest margin at the iterate its last QP started from, and that
QP's slack.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from carrier_landing.aircraft.integrate import rk4_tuple
from carrier_landing.control.gradient.nmpc import held_wind, horizon_inputs, stage_terms
from carrier_landing.control.interface import PREDICTIVE_ONLY, ControllerSetup, Observation
from carrier_landing.control.problem import project_control

INFO_NAMES = ("iterations", "expected_cost", "max_state_margin", "slack", "fallback")
QP_SOLVERS = ("daqp", "qpoases")


STAGE_SIZE = 10  # a stage's state, move and previous move


def _stage_hessian(problem, aircraft) -> ca.Function:
    """``L(z)``: the Hessian of one stage's cost in ``z = (x_{t+1}, u_t, u_{t-1})``."""
    z = ca.SX.sym("z", STAGE_SIZE)
    deck, wind_x, wind_h = ca.SX.sym("deck"), ca.SX.sym("wind_x"), ca.SX.sym("wind_h")
    stage, _ = stage_terms(z[:6], z[6:8], z[8:], deck, wind_x, wind_h, problem, aircraft)
    return ca.Function("stage_hessian", [z, deck, wind_x, wind_h], [ca.hessian(stage, z)[0]])


def _qp_options(name: str) -> dict:
    if name == "qpoases":
        return {"printLevel": "none", "error_on_fail": False, "sparse": False}
    return {"error_on_fail": False}


class CondensedSqp:
    """The condensed SQP of the module docstring.

    Args:
        problem: the shared :class:`~carrier_landing.control.problem.ProblemParams`.
        aircraft: the controller's aircraft model.
        config: :class:`carrier_landing.config.SqpNmpcConfig`.
    """

    knowledge = PREDICTIVE_ONLY  # no lag states, no integral

    info_names = (*INFO_NAMES, "solve_time_s")

    def __init__(self, problem, aircraft, config):
        self.problem, self.aircraft, self.config = problem, aircraft, config
        h, hc = config.horizon, config.control_horizon
        self._h, self._hc, self._n = h, hc, 2 * hc
        u = ca.SX.sym("u", 2 * hc)
        x0 = ca.SX.sym("x0", 6)
        u_prev = ca.SX.sym("u_prev", 2)
        deck = ca.SX.sym("deck", h + 1)
        wind = ca.SX.sym("wind", 2 * (h + 1))
        p = problem
        hessian = _stage_hessian(problem, aircraft)
        cost, margins, stages, curvature = 0, [], [], []
        state, previous = x0, u_prev
        for t in range(h):
            control = u[2 * min(t, hc - 1) : 2 * min(t, hc - 1) + 2]
            state = ca.vertcat(*rk4_tuple(state, control, wind[2 * t], wind[2 * t + 1],
                                          aircraft, p.dt, config.substeps))  # fmt: skip
            met = (deck[t + 1], wind[2 * t + 2], wind[2 * t + 3])
            stage, margin = stage_terms(state, control, previous, *met, p, aircraft)
            cost = cost + stage
            margins.append(ca.vertcat(*margin))
            z = ca.vertcat(state, control, previous)
            stages.append(z)
            curvature.append(hessian(z, *met))
            previous = control
        g = ca.vertcat(*margins)
        z_all = ca.vertcat(*stages)
        params = ca.vertcat(x0, u_prev, deck, wind)
        self._model = ca.Function(
            "condensed",
            [u, params],
            [cost, ca.gradient(cost, u), g, ca.jacobian(ca.vertcat(g, z_all), u),
             ca.vertcat(*curvature)],
        )  # fmt: skip
        self._states = ca.Function("rollout", [u, params], [ca.horzcat(*stages)[:6, :].T])
        # QP in z = (dU, s): increments as rows of A, the margins as rows g + G dU - s <= 0.
        n, m = self._n, g.shape[0]
        self._num_margins = m
        diff = np.zeros((2 * hc, 2 * hc))
        for j in range(hc):
            diff[2 * j : 2 * j + 2, 2 * j : 2 * j + 2] = np.eye(2)
            if j:
                diff[2 * j : 2 * j + 2, 2 * j - 2 : 2 * j] = -np.eye(2)
        self._diff = diff
        sparsity = {"h": ca.Sparsity.dense(n + 1, n + 1), "a": ca.Sparsity.dense(2 * hc + m, n + 1)}
        self._qp = ca.conic("sqp_qp", config.qp_solver, sparsity, _qp_options(config.qp_solver))
        self._step_max = np.tile([p.delta_e_step_max, p.delta_t_step_max], hc)
        self._lower = np.tile([p.delta_e_min, p.delta_t_min], hc)
        self._upper = np.tile([p.delta_e_max, p.delta_t_max], hc)
        self._plan: np.ndarray | None = None
        self.failures = 0

    @property
    def horizon(self) -> int:
        return self._h

    def reset(self, initial_control: np.ndarray) -> None:
        """Forget the previous plan (the next step starts from the last control held)."""
        del initial_control  # every observation carries the control applied last
        self._plan = None
        self.failures = 0

    def _shifted(self) -> np.ndarray:
        """The previous plan a step on: its moves from the second, the last held."""
        moves = self._plan.reshape(self._hc, 2)
        return np.vstack([moves[1:], moves[-1:]]).ravel()

    def _start(self, last: np.ndarray) -> np.ndarray:
        return np.tile(last, self._hc) if self._plan is None else self._shifted()

    def _qp_step(self, u: np.ndarray, params: np.ndarray, last: np.ndarray):
        """One QP from ``u``: ``(du, slack, cost, max margin)``, or ``None`` if it failed."""
        cfg, n = self.config, self._n
        cost, gradient, g, jac, curvature = (np.asarray(v, dtype=float)
                                             for v in self._model(u, params))  # fmt: skip
        g, gradient = g.ravel(), gradient.ravel()
        m = self._num_margins
        # The cost's curvature through each stage's (state, move, previous move): sum_t
        # S_t' L_t S_t with S_t their sensitivity to U (the dynamics' own curvature left out).
        sens = jac[m:].reshape(self._h, STAGE_SIZE, n)
        blocks = curvature.reshape(self._h, STAGE_SIZE, STAGE_SIZE)
        hessian = np.einsum("tzi,tzj->ij", sens, blocks @ sens)
        jac = jac[:m]
        values, vectors = np.linalg.eigh(0.5 * (hessian + hessian.T))
        floor = cfg.hessian_floor * max(float(values.max()), 1e-12)
        h = np.zeros((n + 1, n + 1))
        h[:n, :n] = (vectors * np.maximum(values, floor)) @ vectors.T
        h[n, n] = cfg.slack_quadratic
        f = np.concatenate([gradient, [cfg.slack_linear]])
        increments = self._diff @ u - np.concatenate([last, np.zeros(n - 2)])
        a = np.zeros((n + self._num_margins, n + 1))
        a[:n, :n] = self._diff
        a[n:, :n] = jac
        a[n:, n] = -1.0
        lba = np.concatenate([-self._step_max - increments, np.full(self._num_margins, -np.inf)])
        uba = np.concatenate([self._step_max - increments, -g])
        lbx = np.concatenate([self._lower - u, [0.0]])
        ubx = np.concatenate([self._upper - u, [np.inf]])
        sol = self._qp(h=h, g=f, a=a, lba=lba, uba=uba, lbx=lbx, ubx=ubx)
        z = np.asarray(sol["x"], dtype=float).ravel()
        if not (self._qp.stats().get("success", False) and np.all(np.isfinite(z))):
            return None
        return z[:n], float(z[n]), float(cost.item()), float(g.max())

    def step(self, observation: Observation):
        """Solve at the measured state, the observed wind held over the horizon."""
        wind = held_wind(observation, self._h)
        return self.solve(
            observation.state, observation.last_control, observation.deck_prediction_m, wind
        )

    def solve(self, state, last_control, deck_m, wind) -> tuple[np.ndarray, dict[str, float]]:
        """One control step from ``state`` with the deck term ``deck_m`` (``H + 1``) and the
        wind ``wind`` (``(H + 1, 2)``); returns ``(control, info)``."""
        start = time.perf_counter()
        last = np.asarray(last_control, dtype=float)
        params = horizon_inputs(state, last, deck_m, wind, self._h)
        u = self._start(last)
        iterations, result = 0, None  # result: the last QP that solved
        for _ in range(self.config.sqp_iterations):
            step = self._qp_step(u, params, last)
            if step is None:  # keep the iterate of the last QP that solved, if any
                break
            iterations, result = iterations + 1, step
            u = u + step[0]
            if np.max(np.abs(step[0])) < self.config.step_tolerance:
                break
        if result is None:
            control = self._fallback(last)
            cost = margin = slack = float("nan")
        else:
            self._plan = u
            control = u[:2].copy()
            _, slack, cost, margin = result
        control[0], control[1] = project_control(control[0], control[1], last[0], last[1],
                                                 self.problem)  # fmt: skip
        return control, {
            "iterations": float(iterations),
            "expected_cost": cost,
            "max_state_margin": margin,
            "slack": slack,
            "fallback": 1.0 if result is None else 0.0,
            "solve_time_s": time.perf_counter() - start,
        }

    def _fallback(self, last: np.ndarray) -> np.ndarray:
        """The next move of the previous plan (the plan shifted), or the last control."""
        self.failures += 1
        if self._plan is None or self._hc == 1:
            self._plan = None
            return np.array(last, dtype=float)
        self._plan = self._shifted()
        return self._plan[:2].copy()

    def planned_states(self, state, last_control, deck_m, wind) -> np.ndarray:
        """The states ``X_1 .. X_H`` of the current plan rolled out from ``state``."""
        params = horizon_inputs(state, last_control, deck_m, wind, self._h)
        u = self._plan if self._plan is not None else np.tile(last_control, self._hc)
        return np.asarray(self._states(u, params), dtype=float)


def build_sqp_nmpc(setup: ControllerSetup) -> CondensedSqp:
    """``nmpc-sqp``: the condensed SQP (real-time iteration by default);
    ``setup.settings`` is ``[controller.nmpc_sqp]``."""
    return CondensedSqp(setup.problem, setup.aircraft, setup.settings)
