"""The truth a non-causal controller is given: the true state now and the true deck term
and wind over its horizon (the ``oracle`` bound, ``docs/oracle.md``).

No aircraft knows this. It is handed, through
:attr:`~carrier_landing.control.interface.ControllerSetup.truth`, only to a controller that
asks for it (:func:`carrier_landing.control.registry.is_non_causal`, or a factory with
``non_causal = True``), so that its result bounds what prediction can be worth.

How the future is obtained. The loop steps the run's
:class:`~carrier_landing.environment.disturbances.Environment` once per control period, at
the aircraft's position and at the airspeed of the previous step, and the environment's
random numbers come in a fixed order (one row of each noise stream per step, whatever the
path). A *copy* of the environment in its current state, stepped at the states of a path
``X_{k+1} .. X_{k+H}``, therefore gives exactly the disturbances the plant will meet if it
flies that path:

* the deck (the Eq. 3 filter or the sea deck) does not depend on the path at all: its
  preview is exact;
* the wind does, weakly: the Dryden scales follow the height and the filters advance with
  the airspeed, the air wake follows the range to the ship. Evaluated on the path the plant
  then flies, the preview is exact; on a predicted path it is off by how the wind changes
  between the two paths (``docs/oracle.md`` gives the size).

The copy (:func:`copy.deepcopy`: filter states, noise buffers and the generators' states)
is stepped, never the run's own environment, so a query changes nothing of the run.
"""

from __future__ import annotations

import copy
from typing import NamedTuple

import numpy as np

from carrier_landing.aircraft.model import inertial_velocity
from carrier_landing.aircraft.state import H, X
from carrier_landing.control.interface import frozen
from carrier_landing.environment.disturbances import COL
from carrier_landing.guidance.deck_compensation import DeckCompensation, compensation_weights
from carrier_landing.simulation.log import true_airspeed


class Preview(NamedTuple):
    """The truth over a horizon of ``H`` steps from step ``k`` (read-only arrays).

    Attributes:
        step: ``k``.
        state: the true state at step ``k`` (``x, h, u, w, theta, q``).
        deck_m: the true deck heave at steps ``k .. k+H``.
        deck_term_m: the reference's deck term at the same steps: ``deck_m`` weighted by the
            deck-motion compensation schedule for the true state (what
            ``Observation.deck_prediction_m`` predicts; ``guidance/deck_compensation.py``).
        wind: ``(H + 1, 2)``: the true ``wind_x, wind_h`` at steps ``k .. k+H``: row 0 is
            the wind the plant meets now, rows ``1 .. H`` the wind at the path's states.
    """

    step: int
    state: np.ndarray
    deck_m: np.ndarray
    deck_term_m: np.ndarray
    wind: np.ndarray


class TruthPreview:
    """The truth of one run, as the loop knows it at the current step.

    The loop calls :meth:`update` each step, after stepping the environment; a non-causal
    controller calls :meth:`preview` during that step.

    Args:
        environment: the run's environment (read, never stepped).
        deck_compensation: the run's deck-motion compensation schedule.
        dt_s: the control period.
    """

    def __init__(self, environment, deck_compensation: DeckCompensation, dt_s: float):
        self._environment = environment
        self._schedule = deck_compensation
        self._dt = float(dt_s)
        self._step: int | None = None
        self._state: np.ndarray | None = None
        self._truth = None

    def update(self, k: int, state: np.ndarray, truth) -> None:
        """Record step ``k``: the true state and its
        :class:`~carrier_landing.simulation.log.Truth` (the environment has been stepped at
        step ``k``)."""
        self._step = int(k)
        self._state = frozen(state)
        self._truth = truth

    @property
    def step(self) -> int | None:
        """The step last recorded (``None`` before the first)."""
        return self._step

    @property
    def state(self) -> np.ndarray:
        """The true state at the current step."""
        self._check()
        return self._state

    @property
    def wind_now(self) -> np.ndarray:
        """The true ``wind_x, wind_h`` of the current step."""
        self._check()
        return frozen([self._truth.wind_x_mps, self._truth.wind_h_mps])

    def _check(self) -> None:
        if self._step is None:
            raise RuntimeError("the truth preview has no step yet: the loop updates it")
        if self._environment.step_index != self._step + 1:
            raise RuntimeError(
                f"the truth preview is of step {self._step} but the environment is at step "
                f"{self._environment.step_index - 1}: query it during the step it describes"
            )

    def preview(self, path_states, schedule_state=None) -> Preview:
        """The truth over the next ``H`` steps along ``path_states`` (``(H, 6)``: the states
        at steps ``k+1 .. k+H``; ``H = 0``: an empty path). ``schedule_state``: the state
        the deck term's compensation weights are evaluated at (its range and closing speed;
        default the true state; a bound that is not given the state passes the measured
        one).

        The environment copy is stepped at each state's position, with the airspeed of the
        step before (as the loop does): the true airspeed now for step ``k+1``, then the
        airspeed of each path state in the wind just previewed there.
        """
        self._check()
        path = np.asarray(path_states, dtype=float).reshape(-1, 6)
        steps = path.shape[0]
        deck = np.empty(steps + 1)
        wind = np.empty((steps + 1, 2))
        deck[0] = self._truth.deck_m
        wind[0] = self._truth.wind_x_mps, self._truth.wind_h_mps
        if steps:
            future = copy.deepcopy(self._environment)
            airspeed = self._truth.airspeed_mps
            for j in range(steps):
                out = future.step(path[j, X], path[j, H], airspeed)
                deck[j + 1] = out[COL["deck_heave_m"]]
                wind[j + 1] = out[COL["wind_u_mps"]], -out[COL["wind_w_mps"]]
                airspeed = true_airspeed(path[j], wind[j + 1, 0], wind[j + 1, 1])
        weigh = self._state if schedule_state is None else np.asarray(schedule_state, float)
        x_dot, _ = inertial_velocity(weigh)
        weights = compensation_weights(self._schedule, weigh[X], x_dot, self._dt, steps)
        return Preview(self._step, self._state, frozen(deck), frozen(weights * deck), frozen(wind))
