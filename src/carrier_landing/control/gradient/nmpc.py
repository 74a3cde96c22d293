"""Gradient-based NMPC baseline (the paper's MATLAB ``nlmpc`` stand-in), built with CasADi.

The NLP is built from the *same* functions as the CAPF controllers, evaluated on CasADi
``SX`` symbols: the model (:func:`~carrier_landing.aircraft.model.longitudinal_derivatives`
through :func:`~carrier_landing.aircraft.integrate.rk4_tuple`, the same RK4 the CAPF predicts
with), the stage cost and the state-constraint margins of
:mod:`carrier_landing.control.problem`. No second copy of any equation exists.

Multiple shooting over ``H`` steps: decision variables ``U_0 .. U_{Hc-1}`` (moves; the
last is held to the end of the horizon, as for the CAPF) and ``X_1 .. X_H``; equality
constraints ``X_{t+1} = RK4(X_t, U_t)``; the input box (Eq. 13) as variable bounds; the
increment bounds (Eq. 14) and the normalised state margins (Eqs. 15-21, ``<= 0``) as
inequality constraints. Parameters: the measured state, the last applied control, the
predicted deck heave over the horizon and the wind at each horizon step.

The wind is a per-stage parameter, ``(H + 1, 2)`` (``wind_x, wind_h`` at steps
``k .. k+H``, the steps of the deck prediction): the shooting step ``t -> t+1`` integrates
with the wind of step ``t`` held (as the plant does over a control period), and the cost
and margins at ``X_{t+1}`` use the wind of step ``t+1`` (the air the aircraft meets there).
The causal controllers (:meth:`GradientNMPC.step`) know only the wind observed now and
pass it repeated, which is the held-wind problem exactly; the non-causal ``oracle``
(:mod:`carrier_landing.control.gradient.oracle`) passes the true future wind
(:meth:`GradientNMPC.solve`).

* ``nmpc-ipopt`` solves the NLP to convergence with IPOPT (interior point, exact Hessian by
  algorithmic differentiation), warm-started from the shifted previous solution.
* ``nmpc-rti`` performs one SQP iteration per control step (real-time iteration) with
  CasADi's ``sqpmethod`` and its bundled ``qrqp`` QP solver, warm-started the same way.

A failed solve never stops a run: the controller applies the next move of the shifted
previous plan and flags ``fallback`` in ``info``; the closed loop ends the run with
``solver_failed`` after 25 consecutive fallbacks.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from carrier_landing.aircraft.integrate import rk4_tuple
from carrier_landing.control.interface import PREDICTIVE_ONLY, ControllerSetup, Observation
from carrier_landing.control.problem import (
    NUM_STATE_MARGINS,
    load_penalty,
    project_control,
    stage_cost_and_margins,
)

ca.GlobalOptions.setNumpyMode(1)

INFO_NAMES = ("iterations", "expected_cost", "max_state_margin", "fallback", "failures")
# A warm-started iterate that stopped early but is feasible is still a usable plan.
ACCEPTABLE_IPOPT_STATUSES = (
    "Solved_To_Acceptable_Level",
    "Maximum_Iterations_Exceeded",
    "Maximum_CpuTime_Exceeded",
)


def ipopt_options(config) -> dict:
    """IPOPT options tuned for repeated warm-started solves (``docs/control.md``)."""
    return {
        "print_time": False,
        "ipopt": {
            "print_level": 0,
            "sb": "yes",
            "tol": config.tolerance,
            "acceptable_tol": 10 * config.tolerance,
            "acceptable_iter": 3,
            "max_iter": config.max_iterations,
            "max_cpu_time": config.max_cpu_time_s,
            "linear_solver": "mumps",
            "mu_strategy": "adaptive",
            "warm_start_init_point": "yes" if config.warm_start else "no",
            "warm_start_bound_push": 1e-6,
            "warm_start_mult_bound_push": 1e-6,
            "mu_init": 1e-3 if config.warm_start else 0.1,
        },
    }


def rti_options(config) -> dict:
    """One SQP iteration per step with CasADi's qrqp, regularised Hessian."""
    return {
        "print_time": False,
        "print_header": False,
        "print_iteration": False,
        "print_status": False,
        "max_iter": 1,
        "error_on_fail": False,
        "qpsol": "qrqp",
        "convexify_strategy": "eigen-clip",
        "convexify_margin": 1e-4,
        "max_iter_ls": 0,
        # Always take the one step: never declare convergence at the initial point.
        "tol_pr": 1e-14,
        "tol_du": 1e-14,
        "qpsol_options": {"print_iter": False, "print_header": False, "error_on_fail": False},
    }


def held_wind(observation: Observation, horizon: int) -> np.ndarray:
    """The observed wind held over a horizon: ``(H + 1, 2)``, what a causal NMPC knows."""
    now = [float(observation.wind_x_mps), float(observation.wind_h_mps)]
    return np.tile(now, (horizon + 1, 1))


def horizon_inputs(state, last_control, deck_m, wind, horizon: int) -> np.ndarray:
    """The NLP's parameter vector (state, last control, deck term, wind per step), the
    deck term's and the wind's shapes checked against the horizon."""
    wind = np.asarray(wind, dtype=float)
    if wind.shape != (horizon + 1, 2) or np.shape(deck_m) != (horizon + 1,):
        raise ValueError(
            f"wind must be ({horizon + 1}, 2) and deck_m ({horizon + 1},); "
            f"got {wind.shape} and {np.shape(deck_m)}"
        )
    return np.concatenate([np.asarray(state, float), np.asarray(last_control, float),
                           deck_m, wind.ravel()])  # fmt: skip


def stage_terms(state, control, previous_control, deck_m, wind_x, wind_h, problem, aircraft):
    """The stage cost (with the soft load limit where it is on) and the state margins of
    one horizon step, on CasADi symbols: the terms every gradient NMPC sums."""
    stage, margins = stage_cost_and_margins(
        state, control, previous_control, deck_m, wind_x, wind_h, problem
    )
    if problem.q_load > 0.0:
        stage = stage + load_penalty(state, control, wind_x, wind_h, aircraft, problem)
    return stage, margins


class GradientNMPC:
    """Multiple-shooting NMPC solved by IPOPT or by one SQP iteration per step (RTI).

    Args:
        problem: the shared :class:`~carrier_landing.control.problem.ProblemParams`.
        aircraft: the controller's internal aircraft model parameters.
        config: :class:`carrier_landing.config.GradientNmpcConfig`.
        method: ``"ipopt"`` or ``"rti"``.
    """

    knowledge = PREDICTIVE_ONLY  # no lag states, no integral

    info_names = (*INFO_NAMES, "solve_time_s")

    def __init__(self, problem, aircraft, config, method: str = "ipopt"):
        if method not in ("ipopt", "rti"):
            raise ValueError(f"method must be 'ipopt' or 'rti'; got {method!r}")
        self.problem = problem
        self.aircraft = aircraft
        self.config = config
        self.method = method
        self.name = f"nmpc-{method}"
        h, hc = config.horizon, config.control_horizon
        self._h, self._hc = h, hc
        x = [ca.SX.sym(f"x{t}", 6) for t in range(1, h + 1)]
        u = [ca.SX.sym(f"u{m}", 2) for m in range(hc)]
        x0 = ca.SX.sym("x0", 6)
        u_prev = ca.SX.sym("u_prev", 2)
        deck = ca.SX.sym("deck", h + 1)
        wind = ca.SX.sym("wind", 2 * (h + 1))  # (wind_x, wind_h) at steps k .. k+H
        cost = 0
        g, lbg, ubg = [], [], []
        previous_state = x0
        previous_control = u_prev
        p = problem
        for t in range(h):
            control = u[min(t, hc - 1)]
            wx, wh = wind[2 * t], wind[2 * t + 1]  # held over the step t -> t+1
            nxt = ca.vertcat(
                *rk4_tuple(previous_state, control, wx, wh, aircraft, p.dt, config.substeps)
            )
            wx, wh = wind[2 * t + 2], wind[2 * t + 3]  # met at X_{t+1}
            g.append(x[t] - nxt)
            lbg += [0.0] * 6
            ubg += [0.0] * 6
            if t < hc:
                g.append(control - previous_control)
                lbg += [-p.delta_e_step_max, -p.delta_t_step_max]
                ubg += [p.delta_e_step_max, p.delta_t_step_max]
            stage, margins = stage_terms(
                x[t], control, previous_control, deck[t + 1], wx, wh, p, aircraft
            )
            cost = cost + stage
            g.append(ca.vertcat(*margins))
            lbg += [-ca.inf] * NUM_STATE_MARGINS
            ubg += [0.0] * NUM_STATE_MARGINS
            previous_state = x[t]
            previous_control = control
        w = ca.vertcat(*u, *x)
        params = ca.vertcat(x0, u_prev, deck, wind)
        nlp = {"x": w, "p": params, "f": cost, "g": ca.vertcat(*g)}
        options = ipopt_options(config) if method == "ipopt" else rti_options(config)
        self._solver = ca.nlpsol(
            f"nmpc_{method}", "ipopt" if method == "ipopt" else "sqpmethod", nlp, options
        )
        self._cost_fn = ca.Function("J", [w, params], [cost])
        self._g_fn = ca.Function("g", [w, params], [ca.vertcat(*g)])
        self._lbg = np.array(lbg, dtype=float)
        self._ubg = np.array(ubg, dtype=float)
        n_u = 2 * hc
        self._n_u = n_u
        self._lbx = np.concatenate(
            [np.tile([p.delta_e_min, p.delta_t_min], hc), np.full(6 * h, -np.inf)]
        )
        self._ubx = np.concatenate(
            [np.tile([p.delta_e_max, p.delta_t_max], hc), np.full(6 * h, np.inf)]
        )
        self._guess: np.ndarray | None = None
        self._lam_g: np.ndarray | None = None
        self._lam_x: np.ndarray | None = None
        self._plan_u: np.ndarray | None = None
        self.failures = 0
        self.iterations: list[int] = []

    @property
    def horizon(self) -> int:
        return self._h

    def reset(self, initial_control: np.ndarray) -> None:
        """Forget the previous plan (the next solve starts cold from the last control)."""
        del initial_control  # every observation carries the control applied last
        self._guess = self._lam_g = self._lam_x = self._plan_u = None
        self.failures = 0
        self.iterations = []

    def _initial_guess(
        self, state: np.ndarray, last_control: np.ndarray, wind, shift: bool = True
    ) -> np.ndarray:
        """Shifted previous moves (or the last control, cold), rolled out from the measured
        state with the wind of each step (``wind``: ``(H + 1, 2)``), so that the shooting
        constraints hold exactly at the start of the solve. ``shift = False``: the previous
        moves as they are (a second solve of the same step)."""
        h, hc = self._h, self._hc
        if self._guess is not None and self.config.warm_start:
            u = self._guess[: self._n_u].reshape(hc, 2)
            u = np.vstack([u[1:], u[-1:]]) if hc > 1 and shift else u.copy()
        else:
            u = np.tile(last_control, (hc, 1))
        xs = []
        s = np.asarray(state, dtype=float)
        for t in range(h):
            s = np.array(
                rk4_tuple(
                    s,
                    u[min(t, hc - 1)],
                    wind[t, 0],
                    wind[t, 1],
                    self.aircraft,
                    self.problem.dt,
                    self.config.substeps,
                )
            )
            xs.append(s)
        return np.concatenate([u.ravel(), np.concatenate(xs)])

    def warm_start_path(self, state: np.ndarray, last_control: np.ndarray, wind) -> np.ndarray:
        """The states ``X_1 .. X_H`` (``(H, 6)``) the next solve starts from: the shifted
        previous plan rolled out from ``state`` in ``wind`` (``(H + 1, 2)``)."""
        guess = self._initial_guess(state, last_control, np.asarray(wind, dtype=float))
        return guess[self._n_u :].reshape(self._h, 6)

    def planned_states(self) -> np.ndarray | None:
        """The predicted states ``X_1 .. X_H`` of the last successful solve (``None``
        before one, or after a failed one)."""
        return None if self._guess is None else self._guess[self._n_u :].reshape(self._h, 6)

    def step(self, observation: Observation):
        """Solve at the measured state, the observed wind held over the horizon; returns
        ``(control, info)``."""
        wind = held_wind(observation, self._h)
        return self.solve(
            observation.state, observation.last_control, observation.deck_prediction_m, wind
        )

    def solve(
        self, state, last_control, deck_m, wind, shift: bool = True
    ) -> tuple[np.ndarray, dict[str, float]]:
        """Solve from ``state`` with the deck term ``deck_m`` (``H + 1`` values, steps
        ``k .. k+H``) and the wind ``wind`` (``(H + 1, 2)``: ``wind_x, wind_h`` at the same
        steps); returns ``(control, info)`` as :meth:`step`. ``shift = False`` solves the
        same step again, warm-started from the last solution unshifted."""
        start = time.perf_counter()
        state = np.asarray(state, dtype=float)
        last = np.asarray(last_control, dtype=float)
        params = horizon_inputs(state, last, deck_m, wind, self._h)
        wind = np.asarray(wind, dtype=float)
        guess = self._initial_guess(state, last, wind, shift)
        args = {
            "x0": guess,
            "p": params,
            "lbx": self._lbx,
            "ubx": self._ubx,
            "lbg": self._lbg,
            "ubg": self._ubg,
        }
        # sqpmethod with max_iter = 1 takes no step when given multipliers (observed: it
        # returns the initial point with iter_count 0), so the RTI starts from zero duals.
        if self.config.warm_start and self._lam_g is not None and self.method == "ipopt":
            args["lam_g0"] = self._lam_g
            args["lam_x0"] = self._lam_x
        fallback = False
        ok, w, sol, iterations = self._run_solver(args, guess, params)
        if ok:
            self._guess = w
            self._lam_g = np.asarray(sol["lam_g"]).ravel()
            self._lam_x = np.asarray(sol["lam_x"]).ravel()
            control = w[:2].copy()
            self._plan_u = w[: self._n_u].reshape(self._hc, 2)
        else:
            fallback = True
            self.failures += 1
            self._lam_g = self._lam_x = None
            if self._plan_u is not None and self._plan_u.shape[0] > 1:
                control = self._plan_u[1].copy()
                self._plan_u = self._plan_u[1:]
            else:
                control = np.array(last, dtype=float)
            self._guess = None
        # Box and increment limits hold exactly whatever the solver returned.
        control[0], control[1] = project_control(
            control[0], control[1], last[0], last[1], self.problem
        )
        self.iterations.append(iterations)
        expected = float(self._cost_fn(w, params)) if ok else float("nan")
        g = np.asarray(self._g_fn(w, params)).ravel() if ok else None
        margin = float(np.max(g[self._lbg == -np.inf])) if g is not None else float("nan")
        info = {
            "iterations": float(iterations),
            "expected_cost": expected,
            "max_state_margin": margin,
            "fallback": 1.0 if fallback else 0.0,
            "failures": float(self.failures),
            "solve_time_s": time.perf_counter() - start,
        }
        return control, info

    def _run_solver(self, args: dict, guess: np.ndarray, params: np.ndarray):
        """``(ok, w, solution, iterations)`` of one call of the NLP solver."""
        sol = None
        try:
            sol = self._solver(**args)
            stats = self._solver.stats()
            w = np.asarray(sol["x"]).ravel()
            finite = bool(np.all(np.isfinite(w)))
            if self.method == "rti":
                # One SQP iteration is "not converged" by construction: judge it by the
                # constraint violation below.
                ok = finite
            else:
                ok = finite and (
                    bool(stats.get("success", False))
                    or stats.get("return_status") in ACCEPTABLE_IPOPT_STATUSES
                )
            iterations = int(stats.get("iter_count", 0))
        except RuntimeError:
            ok, w, iterations = False, guess, 0
        if ok:
            # IPOPT returns a converged point; one SQP iteration leaves a second-order
            # residual of the shooting constraints (around 1e-3 in m and m/s here), which
            # the next iteration (next control step) keeps reducing.
            ok = self._violation(w, params) < (1e-4 if self.method == "ipopt" else 0.1)
        return ok, w, sol, iterations

    def _violation(self, w: np.ndarray, params: np.ndarray) -> float:
        """Largest violation of the NLP's constraints and bounds at ``w``."""
        g = np.asarray(self._g_fn(w, params)).ravel()
        v = max(
            float(np.max(self._lbg - g, initial=0.0)), float(np.max(g - self._ubg, initial=0.0))
        )
        v = max(
            v, float(np.max(self._lbx - w, initial=0.0)), float(np.max(w - self._ubx, initial=0.0))
        )
        return v if np.isfinite(v) else np.inf


def build_ipopt_nmpc(setup: ControllerSetup) -> GradientNMPC:
    """``nmpc-ipopt``: multiple shooting solved to convergence by IPOPT;
    ``setup.settings`` is ``[controller.nmpc]``."""
    return GradientNMPC(setup.problem, setup.aircraft, setup.settings, "ipopt")


def build_rti_nmpc(setup: ControllerSetup) -> GradientNMPC:
    """``nmpc-rti``: one SQP iteration per step (real-time iteration);
    ``setup.settings`` is ``[controller.nmpc]``."""
    return GradientNMPC(setup.problem, setup.aircraft, setup.settings, "rti")
