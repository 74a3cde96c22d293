"""CAPF-NMPC against answers known independently, and its hard guarantees.

The independent answers (quadrature, direct rollouts, BFGS) are in ``capf_oracles.py``;
Monte Carlo tolerances come from independent repetitions (seeds) of the CAPF.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize
from scipy.stats import t as student_t

from capf_oracles import (
    LIMITS,
    PRESET,
    PROBLEM,
    TRIM,
    WIND,
    held_move_neg_log_likelihood,
    make_controller,
    observe,
    posterior_by_quadrature,
    start_state,
)
from carrier_landing.aircraft.integrate import rk4_tuple
from carrier_landing.control.problem import project_control, state_margins

# A state where the likelihood pulls on both channels and the constraint-aware barrier is of
# order one: 6 m/s of extra body-axis w (the short period answers with pitch rates that
# reach the |q| <= 1 rad/s constraint inside the horizon) and 4 m/s slow. Here the barrier
# moves the elevator answer by ~3 posterior std, and the prior still covers the posterior
# well (importance-sampling ESS ~ 500 of 20 000 draws).
ACTIVE = start_state()
ACTIVE[3] += 6.0
ACTIVE[2] -= 4.0
ACTIVE_STD = (0.01, 0.04)
ACTIVE_TEMPERATURE = 20.0


def _repeat(make, x0, horizon, seeds):
    us = []
    for seed in seeds:
        u, info = make(seed).step(observe(x0, np.zeros(horizon + 1)))
        assert info["fallback"] == 0.0
        us.append(u)
    return np.array(us)


@pytest.fixture(scope="module")
def active_posterior():
    right = posterior_by_quadrature(ACTIVE, ACTIVE_STD, ACTIVE_TEMPERATURE)
    wrong = posterior_by_quadrature(
        ACTIVE, ACTIVE_STD, ACTIVE_TEMPERATURE, barrier_scaled_by_temperature=True
    )
    assert right[2] < 1e-6  # the grid holds the posterior
    return right, wrong


@pytest.mark.parametrize(
    "smoother, threshold, resampling",
    [
        ("genealogy", 0.0, "systematic"),
        ("genealogy", 0.5, "systematic"),
        ("genealogy", 1.0, "multinomial"),
        ("ffbsm", 0.5, "systematic"),
    ],
)
def test_capf_mean_is_the_constraint_aware_posterior_mean(
    active_posterior, smoother, threshold, resampling
):
    """The smoothed weighted mean is the posterior mean of Eqs. 33-35 with the scaling of
    docs/control.md (cost over lambda, barrier not), found by 2-D quadrature."""
    (mean, _, _), (wrong, _, _) = active_posterior
    n = 5000 if smoother == "ffbsm" else 20_000
    reps = 8
    us = _repeat(
        lambda s: make_controller(
            n, ACTIVE_STD, ACTIVE_TEMPERATURE, smoother, threshold, seed=s, resampling=resampling
        ),
        ACTIVE,
        8,
        range(reps),
    )
    se = us.std(axis=0, ddof=1) / np.sqrt(reps)
    q = student_t.ppf(0.9995, reps - 1)
    assert np.all(np.abs(us.mean(axis=0) - mean) < q * se), (us.mean(axis=0), mean, se)
    # The test can fail: trim (on both channels) and the target with the barrier wrongly
    # divided by lambda are each many interval widths away.
    assert np.all(np.abs(mean - TRIM.control()) > 3 * q * se)
    assert abs(mean[0] - wrong[0]) > 3 * q * se[0]


def test_capf_approaches_the_cost_minimiser_as_temperature_falls():
    """With a small temperature the posterior mean tends to the minimiser of the same
    negative log-likelihood, found here by BFGS."""
    x0 = start_state(dh=0.5)
    deck = np.zeros(9)
    u_prev = TRIM.control()
    temperature = 1e-3

    def objective(u):
        return temperature * held_move_neg_log_likelihood(x0, u, u_prev, deck, temperature)

    best = minimize(objective, u_prev, method="BFGS", options={"gtol": 1e-10}).x
    u, _ = make_controller(20_000, 0.05, temperature, seed=4).step(observe(x0, deck))
    np.testing.assert_allclose(u, best, atol=2e-3)
    assert np.abs(best - u_prev).max() > 0.01  # a non-trivial answer


def test_best_output_is_the_lowest_cost_first_move():
    """``output = "best"`` returns the first move with the largest smoothed weight; without
    resampling and with one held move that is the particle of least negative log-likelihood,
    recomputed here by rolling each move out directly."""
    x0 = start_state(dh=1.0)
    temperature = 50.0
    c = make_controller(64, 0.02, temperature, threshold=0.0, seed=11, output="best")
    u, _ = c.step(observe(x0, np.zeros(9)))
    moves = c.workspace.controls[1]
    nll = [
        held_move_neg_log_likelihood(x0, m, TRIM.control(), np.zeros(9), temperature) for m in moves
    ]
    np.testing.assert_array_equal(u, moves[int(np.argmin(nll))])
    mean, _ = make_controller(64, 0.02, temperature, threshold=0.0, seed=11).step(
        observe(x0, np.zeros(9))
    )
    assert np.abs(mean - u).max() > 1e-4  # "best" is not the mean


def test_ffbsm_equals_genealogy_without_jitter_for_one_held_move():
    x0 = start_state()
    # Resampling kept (held_importance_sampling off): the case where the two could differ.
    a = make_controller(200, 0.02, 0.5, "genealogy", 0.5, seed=7, held_importance_sampling=False)
    b = make_controller(200, 0.02, 0.5, "ffbsm", 0.5, seed=7, held_importance_sampling=False)
    ua, ia = a.step(observe(x0, np.zeros(9)))
    ub, _ = b.step(observe(x0, np.zeros(9)))
    assert ia["num_resamples"] > 0  # the case where the two could differ
    np.testing.assert_allclose(ua, ub, rtol=1e-10, atol=1e-12)


def test_same_seed_same_control():
    x0 = start_state()
    u1, _ = make_controller(64, 0.02, 0.5, seed=3).step(observe(x0, np.zeros(9)))
    u2, _ = make_controller(64, 0.02, 0.5, seed=3).step(observe(x0, np.zeros(9)))
    u3, _ = make_controller(64, 0.02, 0.5, seed=4).step(observe(x0, np.zeros(9)))
    assert np.array_equal(u1, u2)
    assert not np.array_equal(u1, u3)


def _in_set(moves, previous):
    """Per-particle membership of the box-and-increment set (Eqs. 13-14), elementwise."""
    p = PROBLEM
    e, t = moves[..., 0], moves[..., 1]
    return (
        (p.delta_e_min <= e)
        & (e <= p.delta_e_max)
        & (p.delta_t_min <= t)
        & (t <= p.delta_t_max)
        & (np.abs(e - previous[..., 0]) <= p.delta_e_step_max + 1e-12)
        & (np.abs(t - previous[..., 1]) <= p.delta_t_step_max + 1e-12)
    )


@pytest.mark.parametrize("control_horizon", [1, 6])
def test_improved_projects_every_particle_and_traditional_does_not(control_horizon):
    """Hybrid constraints (Eq. 36): every particle's move of the improved method lies in the
    box-and-increment set of its parent's move; the traditional method's particles (soft
    input constraints) leave it. A wide sampling std makes most raw draws infeasible."""
    x0 = start_state()
    u_prev = np.array([0.9, 0.95])  # near the elevator and throttle limits
    for improved in (True, False):
        c = make_controller(
            400, 0.4, 1e6, threshold=0.5, seed=5, horizon=6, control_horizon=control_horizon,
            improved=improved,
        )  # fmt: skip
        c.reset(u_prev)
        c.step(observe(x0, np.zeros(7), u_prev))
        ws = c.workspace
        ok = []
        for t in range(1, control_horizon + 1):
            parents = ws.parents[t]
            previous = np.broadcast_to(u_prev, (400, 2)) if t == 1 else ws.controls[t - 1][parents]
            ok.append(_in_set(ws.controls[t], previous))
        ok = np.array(ok)
        if improved:
            assert ok.all()
            # ... and they are the projections of the raw draws, not some other point.
            raw, prev1 = ws.raw_controls[1], np.broadcast_to(u_prev, (400, 2))
            projected = np.array(
                [
                    project_control(r[0], r[1], p[0], p[1], PROBLEM)
                    for r, p in zip(raw, prev1, strict=True)
                ]
            )
            np.testing.assert_array_equal(ws.controls[1], projected)
        else:
            assert ok.mean() < 0.5


def test_prior_centres_incremental_versus_trim():
    """With flat weights (huge temperature) the first moves are the prior draws: centred on
    the last applied control for the improved method (Eqs. 30-32), on trim for the
    traditional one, with the configured spread."""
    x0 = start_state()
    u_prev = TRIM.control() + np.array([0.05, -0.1])
    std = np.array([0.01, 0.02])
    n = 4000
    for improved, centre in ((True, u_prev), (False, TRIM.control())):
        c = make_controller(n, std, 1e9, seed=2, improved=improved)
        c.reset(u_prev)
        c.step(observe(x0, np.zeros(9), u_prev))
        draws = c.workspace.raw_controls[1]
        assert np.all(np.abs(draws.mean(axis=0) - centre) < 5 * std / np.sqrt(n))
        assert np.all(np.abs(draws.std(axis=0) / std - 1.0) < 0.06)


@pytest.mark.parametrize(
    "resampling, expected_fraction", [("systematic", 1.0), ("multinomial", None)]
)
def test_resampling_scheme_inside_the_capf(resampling, expected_fraction):
    """Flat weights and resampling at every step (threshold 1): systematic resampling keeps
    every particle once, multinomial keeps a fraction 1 - (1 - 1/N)^N ~ 1 - 1/e after one
    step and fewer after each further step (a distinct-ancestor count known in closed form
    for one step)."""
    n = 2000
    x0 = start_state()
    c = make_controller(n, 0.01, 1e9, threshold=1.0, seed=9, horizon=2, resampling=resampling)
    _, info = c.step(observe(x0, np.zeros(3)))
    assert info["num_resamples"] == 1
    surviving = np.unique(c.workspace.resampled[1]).size / n
    if expected_fraction is not None:
        assert surviving == expected_fraction
    else:
        p = 1 - (1 - 1 / n) ** n
        assert abs(surviving - p) < 4 * np.sqrt(p * (1 - p) / n) + 0.01


def test_temperature_adaptation_reaches_the_target_ess():
    """Started 10^6 too cold (ESS ~ 1), the adapted temperature brings the first-move ESS
    fraction to the 20 % target within 20 steps: afterwards the median fraction is within a
    factor 1.5 of it (one step's ESS with N = 200 scatters by a factor ~2 either way)."""
    x0 = start_state(dh=2.0)
    target = 0.2
    c = make_controller(200, 0.01, 1e-6, seed=1, target_ess_fraction=target)
    fractions = []
    for _ in range(40):
        # The same problem every step: trim as the last control (reset would reset lambda).
        _, info = c.step(observe(x0, np.zeros(9), TRIM.control()))
        fractions.append(info["ess_first_moves"] / 200)
    fractions = np.array(fractions)
    assert fractions[0] < 0.05
    assert target / 1.5 < np.median(fractions[20:]) < target * 1.5, fractions


@given(
    dh=st.floats(-40, 40),
    dq=st.floats(-2, 2),
    du=st.floats(-25, 25),
    de_prev=st.floats(-1, 1),
    dt_prev=st.floats(0, 1),
    std=st.floats(0.001, 1.0),
    n=st.integers(2, 64),
    horizon=st.integers(1, 12),
    smoother=st.sampled_from(["genealogy", "ffbsm"]),
    improved=st.booleans(),
    seed=st.integers(0, 2**31),
)
@settings(max_examples=100, deadline=None)
def test_capf_controls_never_violate_hard_limits(
    dh, dq, du, de_prev, dt_prev, std, n, horizon, smoother, improved, seed
):
    """Both methods: the improved one by projection, the traditional one (soft input
    constraints) by saturating its estimate on output."""
    x0 = start_state(dh)
    x0[5] += dq
    x0[2] += du
    c = make_controller(n, std, 0.5, smoother, 0.5, seed=seed, horizon=horizon, improved=improved)
    c.reset(np.array([de_prev, dt_prev]))
    u, info = c.step(observe(x0, np.zeros(horizon + 1), np.array([de_prev, dt_prev])))
    assert np.all(np.isfinite(u))
    assert LIMITS.delta_e_min <= u[0] <= LIMITS.delta_e_max
    assert LIMITS.delta_t_min <= u[1] <= LIMITS.delta_t_max
    assert abs(u[0] - de_prev) <= LIMITS.delta_e_step_max + 1e-12
    assert abs(u[1] - dt_prev) <= LIMITS.delta_t_step_max + 1e-12


def test_infeasible_everything_falls_back_to_previous_control():
    x0 = start_state()
    x0[2] = np.nan  # a broken measurement: every particle's cost is non-finite
    c = make_controller(32, 0.02, 0.5)
    u, info = c.step(observe(x0, np.zeros(9)))
    assert info["fallback"] == 1.0
    np.testing.assert_array_equal(u, TRIM.control())
    assert info["hard_violation"] == 0.0


@pytest.mark.parametrize("improved", [True, False])
def test_a_fallback_reports_how_far_the_last_control_lies_outside_the_box(improved):
    """A fallback returns the last control; where that lies above the elevator's box (an
    observation may say anything), ``hard_violation`` is its excess, by hand."""
    x0 = start_state()
    x0[2] = np.nan
    c = make_controller(32, 0.02, 0.5, improved=improved)
    last = np.array([LIMITS.delta_e_max + 0.03, TRIM.delta_t])
    u, info = c.step(observe(x0, np.zeros(9), last))
    assert info["fallback"] == 1.0
    assert info["hard_violation"] == pytest.approx(0.03, rel=1e-9)


def _narrow_box_controller(n, temperature, threshold, seed=3):
    """The improved CAPF with an input box that ends just above trim, so that the projection
    moves most particles (the cost and margins do not depend on the box)."""
    narrow = PROBLEM._replace(delta_e_max=TRIM.delta_e + 0.01, delta_t_max=TRIM.delta_t + 0.02)
    return make_controller(n, (0.02, 0.04), temperature, "genealogy", threshold, seed=seed,
                           problem=narrow)  # fmt: skip


@pytest.mark.parametrize("deck", [np.zeros(9), np.linspace(0.0, 0.4, 9)], ids=["still", "ramp"])
def test_every_weight_and_diagnostic_against_direct_rollouts(deck):
    """Without resampling each particle keeps its one held move, so its filtering weight
    after t stages is softmax(-nll_t) of that (projected) move, with nll_t rolled out
    directly; the smoothed weights, the ESS, the expected and best cost, the distinct
    count and the worst state margin of the lowest-cost path all follow from those. With a
    deck that rises 0.05 m a step the cost at horizon step t reads the deck predicted for
    t (a kernel that read another step's deck would weigh the moves differently)."""
    from capf_oracles import held_move_sums

    n, temperature = 300, 20.0
    x0 = start_state(1.0)
    u_prev = TRIM.control()
    c = _narrow_box_controller(n, temperature, 0.0)
    _, info = c.step(observe(x0, deck))
    ws = c.workspace
    moves = ws.controls[1]
    assert (ws.raw_controls[1] != moves).any(axis=1).mean() > 0.4  # the projection moved them
    ess = []
    for t in range(1, 9):
        nll = np.array(
            [held_move_neg_log_likelihood(x0, m, u_prev, deck, temperature, t) for m in moves]
        )
        w = np.exp(-(nll - nll.min()))
        w /= w.sum()
        np.testing.assert_allclose(ws.weights[t], w, rtol=1e-7, atol=1e-12)
        ess.append(1.0 / np.sum(w * w))
    smoothed = ws.smoothed
    np.testing.assert_allclose(smoothed, w, rtol=1e-7, atol=1e-12)
    costs = np.array(
        [
            held_move_sums(
                x0, m[0], m[1], u_prev, deck, WIND[0], WIND[1], PRESET.params, PROBLEM, 8, 10, 10
            )[0]
            for m in moves
        ]
    )
    assert info["ess_first_moves"] == pytest.approx(ess[-1], rel=1e-7)
    assert info["ess_min"] == pytest.approx(min(ess), rel=1e-7)
    assert info["expected_cost"] == pytest.approx(np.sum(w * costs), rel=1e-9)
    assert info["best_cost"] == pytest.approx(costs.min(), rel=1e-12)
    assert info["distinct_first_moves"] == np.sum(w > 1e-12)
    assert 1 < info["distinct_first_moves"] <= n
    best = moves[np.argmin(costs)]
    s = tuple(x0)
    worst = -np.inf
    for _ in range(8):
        s = rk4_tuple(s, tuple(best), WIND[0], WIND[1], PRESET.params, PROBLEM.dt, 1)
        worst = max(worst, *state_margins(s, WIND[0], WIND[1], PROBLEM))
    assert info["max_state_margin"] == pytest.approx(worst, rel=1e-12)
    assert info["temperature"] == temperature and info["fallback"] == 0.0
    assert info["num_resamples"] == 0


def test_path_costs_follow_the_genealogy_through_resampling():
    """Resampling at every step: each final particle's path cost is the direct rollout of
    the one held move of its root (a particle's path is deterministic given that move), so
    the recorded costs must follow the parents through every resampling; the expected and
    best costs are then those of the rolled-out paths."""
    from capf_oracles import held_move_sums

    x0, deck = start_state(1.0), np.zeros(9)
    c = _narrow_box_controller(200, 20.0, 1.0)
    _, info = c.step(observe(x0, deck))
    ws = c.workspace
    assert info["num_resamples"] == 7
    roots = ws.roots[8]
    assert len(np.unique(roots)) < 100  # the resampling copied and dropped paths
    moves = ws.controls[1]
    rolled = {
        r: held_move_sums(x0, moves[r, 0], moves[r, 1], TRIM.control(), deck, WIND[0],
                          WIND[1], PRESET.params, PROBLEM, 8, 10, 10)[0]
        for r in np.unique(roots)
    }  # fmt: skip
    expected = np.array([rolled[r] for r in roots])
    np.testing.assert_allclose(ws.path_costs[8], expected, rtol=1e-10)
    assert info["expected_cost"] == pytest.approx(np.sum(ws.weights[8] * expected), rel=1e-9)
    assert info["best_cost"] == pytest.approx(expected.min(), rel=1e-10)


def test_ess_diagnostics_with_resampling_at_every_step():
    """Resampling at every step: the stage ESS is that of each stage's normalised weights,
    the first-move ESS that of the smoothed weights (far smaller: the genealogy collapses)."""
    c = _narrow_box_controller(300, 20.0, 1.0)
    _, info = c.step(observe(start_state(1.0), np.zeros(9)))
    stage_ess = [1.0 / np.sum(c.workspace.weights[t] ** 2) for t in range(1, 9)]
    smoothed = c.workspace.smoothed
    assert info["num_resamples"] == 7
    assert info["ess_min"] == pytest.approx(min(stage_ess), rel=1e-12)
    assert info["ess_first_moves"] == pytest.approx(1.0 / np.sum(smoothed**2), rel=1e-12)
    assert info["ess_first_moves"] < 0.5 * info["ess_min"]
    np.testing.assert_allclose(smoothed.sum(), 1.0, rtol=1e-12)


def test_state_jitter_is_the_virtual_process_noise_at_every_step():
    """Eq. 9's W_t: with flat weights, the jittered state minus its parent's state has mean
    0 and the configured std in every component at every step, the first included."""
    jitter = np.array([0.5, 0.4, 0.3, 0.2, 0.01, 0.05])
    n = 4000
    c = make_controller(n, 0.01, 1e9, threshold=0.0, seed=6, horizon=3, jitter=tuple(jitter))
    c.step(observe(start_state(), np.zeros(4)))
    for t in range(3):
        parents = c.workspace.parents[t + 1]
        eps = c.workspace.jittered_states[t + 1] - c.workspace.states[t][parents]
        assert np.all(np.abs(eps.mean(axis=0)) < 5 * jitter / np.sqrt(n)), t
        assert np.all(np.abs(eps.std(axis=0) / jitter - 1.0) < 0.06), t


def test_no_state_jitter_unless_asked_for():
    """A CapfController built without ``state_jitter`` adds no virtual process noise: every
    particle's propagated-from state is exactly its parent's."""
    from carrier_landing.control.capf.controller import CapfController

    settings_ = make_controller(50, 0.01, 1.0, threshold=0.5, horizon=4).settings
    c = CapfController(settings_, PROBLEM, PRESET.params, np.random.default_rng(0))
    c.reset(TRIM.control())
    c.step(observe(start_state(), np.zeros(5)))
    ws = c.workspace
    for t in range(4):
        np.testing.assert_array_equal(ws.jittered_states[t + 1], ws.states[t][ws.parents[t + 1]])
