"""The design of the ``acls-pid`` gains: sequential loop shaping on the discrete linearisation.

The structure (:mod:`carrier_landing.control.linear.acls`), deviations from trim, per control
period ``dt``::

    glide-slope loop   hdot_c = hdot_ref - K_h e_h                  (the ship's command)
    flight-path loop   eps    = hdot_c - hdot = -K_h e_h - e_h_dot
                       I     <- I + dt eps
                       delta_e = K_q q - K_hdot eps - K_i I          (pitch-rate damping K_q)
    APC                V_f    <- V_f + a (V_a - V_f),  a = 1 - exp(-dt / T_V)
                       J     <- J + dt (V_f - V_ref)
                       delta_t = -K_V (V_f - V_ref) - K_Vi J

``e_h = h - h_ref`` is the height above the deck-compensated glide slope of Eq. (7) and
``e_h_dot = hdot - hdot_ref`` its rate (``hdot_ref`` carries the deck's rate), so the
flight-path loop holds the commanded altitude rate and its integral is the integral of the
glide-path error (``int eps = -e_h - K_h int e_h``): the F/A-18A ACLS's "altitude-rate
command plus path error with integral" (Urnes & Hess 1985, as recalled in
``shared/reference/realism.md`` section 4). ``hdot = V gamma``, so this is a flight-path loop.

**Design model.** :func:`~carrier_landing.control.linear.linearize.glide_path_model` at the trim:
the model's Jacobians, zero-order hold over ``dt``, plus first-order actuator lags where the
run has them. The controller above is already discrete (forward-Euler integrators, the
exact first-order filter), so every loop below is the exact discrete loop the controller
flies around the linearised plant.

**Sequential loop closure** (inner to outer), each loop shaped at one frequency:

1. *Flight path* (elevator; the other loops open): ``K_i = K_hdot w_fp / r_I`` puts the
   integral's zero a factor ``r_I`` below the crossover ``w_fp``; ``(K_hdot, K_q)`` solve
   ``L(e^{j w_fp dt}) = e^{j (PM_fp - 180 deg)}`` (one complex equation, linear in the gains).
   Where that needs ``K_q < 0`` the airframe's own damping already gives more phase margin
   than asked: ``K_q = 0`` and ``K_hdot`` sets the crossover.
2. *Glide slope* (the command ``hdot_c``; flight-path loop closed): ``K_h`` puts the
   crossover at ``w_gs``.
3. *APC* (throttle; elevator loops closed): ``(K_V, K_Vi)`` solve the same equation at
   ``w_V``, ``PM_V`` (``K_V = 0`` if it would be negative).

Then every loop is broken in turn with all the others closed (loop-at-a-time margins at the
elevator, the throttle and the command ``hdot_c``), and the design is rejected unless each
has a gain margin of at least ``min_gain_margin_db`` at every phase crossover (up and down)
and a phase margin of at least ``min_phase_margin_deg`` at every gain crossover
(the 6 dB / 45 deg of MIL-F-9490D for a flight-control loop, a lead, recalled).

**Deck-motion compensation.** The reference's deck term passes through a lead
``(1 + T_z s) / (1 + T_p s)`` with ``T_z = sqrt(a) / w_d``, ``T_p = 1 / (sqrt(a) w_d)``
(its phase lead peaks at the deck's frequency ``w_d``), ``a`` chosen to minimise the height
error per metre of deck motion at ``w_d`` on the linear closed loop; the ACLS's DMC lead
network cancels the path's lag at 0.3-1 rad/s the same way (``realism.md`` section 4).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy.optimize import minimize_scalar

from carrier_landing.control.linear.linearize import (
    E_H,
    Q_DEV,
    GlidePathModel,
    LoopMargins,
    frequency_response,
    glide_path_model,
    margins_report,
    stability_margins,
)

BREAK_POINTS = ("elevator", "throttle", "climb_command")
_EXOGENOUS = 4  # w (the broken loop's input), d (into de_h/dt), m_e, m_r (measurement offsets)
MAX_LEAD_RATIO = 10.0
MAX_PASSES = 50


class AclsSpec(NamedTuple):
    """What the design is asked for (``[controller.acls]``, :class:`carrier_landing.config.
    AclsConfig`, has the same fields with their ranges)."""

    flight_path_crossover_radps: float = 3.0
    flight_path_phase_margin_deg: float = 60.0
    integral_zero_ratio: float = 5.0
    glide_slope_crossover_radps: float = 1.0
    apc_crossover_radps: float = 0.4
    apc_phase_margin_deg: float = 60.0
    airspeed_filter_s: float = 0.5
    deck_frequency_radps: float = 0.6
    deck_lead: bool = True
    min_gain_margin_db: float = 6.0
    min_phase_margin_deg: float = 45.0


class AclsGains(NamedTuple):
    """The gains of the law in the module docstring (SI units, radians)."""

    k_q: float  # rad of elevator per rad/s of pitch rate
    k_hdot: float  # rad per m/s of altitude-rate error
    k_i: float  # rad per m of its integral
    k_h: float  # (m/s) per m: the glide-slope loop's commanded rate per metre of error
    k_v: float  # throttle per m/s of airspeed error
    k_vi: float  # throttle per m of its integral
    airspeed_filter_s: float
    lead_zero_s: float  # T_z of the deck lead (0 with T_p: no lead)
    lead_pole_s: float  # T_p


class AclsDesign(NamedTuple):
    """A finished design: gains, what was asked, what came out."""

    spec: AclsSpec
    gains: AclsGains
    model: GlidePathModel
    margins: tuple[LoopMargins, ...]
    closed_loop_spectral_radius: float
    deck_following: complex  # (h - h_slope) / z_d at the deck frequency, with the lead
    deck_following_no_lead: complex
    lead_ratio: float


def closed_loop(model: GlidePathModel, gains: AclsGains, break_at: str | None = None):
    """The linear closed loop as a discrete state space ``(A, B, C, D)``.

    State: the model's, then the integrator ``I``, the airspeed filter's last output and the
    APC integrator ``J``. Inputs: ``w`` (replaces the signal at ``break_at``: ``"elevator"``,
    ``"throttle"`` or ``"climb_command"``; unused when ``None``), ``d`` (adds to
    ``de_h/dt``), ``m_e`` and ``m_r`` (add to the measured ``e_h`` and ``e_h_dot``).
    Outputs: the signal at ``break_at`` as the controller computes it (0 when ``None``) and
    the model's ``e_h``. The loop gain at the break is ``L = -(C (zI - A)^-1 B + D)[0, 0]``.
    """
    if break_at is not None and break_at not in BREAK_POINTS:
        raise ValueError(f"break_at must be one of {', '.join(BREAK_POINTS)}; got {break_at!r}")
    n = model.a_d.shape[0]
    nx = n + 3
    i_int, i_filt, i_apc = n, n + 1, n + 2
    width = nx + _EXOGENOUS
    iw, idist, ime, imr = nx, nx + 1, nx + 2, nx + 3

    def unit(i):
        row = np.zeros(width)
        row[i] = 1.0
        return row

    def over_state(c):
        row = np.zeros(width)
        row[:n] = c
        return row

    g, dt = gains, model.dt
    e_meas = unit(E_H) + unit(ime)
    edot_meas = over_state(model.c_rate) + unit(idist) + unit(imr)
    hc_comp = -g.k_h * e_meas
    hc = unit(iw) if break_at == "climb_command" else hc_comp
    eps = hc - edot_meas
    de_comp = g.k_q * unit(Q_DEV) - g.k_hdot * eps - g.k_i * unit(i_int)
    de = unit(iw) if break_at == "elevator" else de_comp
    a_f = 1.0 - math.exp(-dt / g.airspeed_filter_s)
    v_f = (1.0 - a_f) * unit(i_filt) + a_f * over_state(model.c_airspeed)
    dt_comp = -g.k_v * v_f - g.k_vi * unit(i_apc)
    dthr = unit(iw) if break_at == "throttle" else dt_comp

    nxt = np.zeros((nx, width))
    nxt[:n, :n] = model.a_d
    nxt[:n] += np.outer(model.b_d[:, 0], de) + np.outer(model.b_d[:, 1], dthr)
    nxt[:n, idist] += model.g_d[:, 0]
    nxt[i_int] = unit(i_int) + dt * eps
    nxt[i_filt] = v_f
    nxt[i_apc] = unit(i_apc) + dt * v_f
    returned = {"climb_command": hc_comp, "elevator": de_comp, "throttle": dt_comp}
    out = np.vstack([returned.get(break_at, np.zeros(width)), unit(E_H)])
    return nxt[:, :nx], nxt[:, nx:], out[:, :nx], out[:, nx:]


def loop_gain(model: GlidePathModel, gains: AclsGains, break_at: str, omega_radps) -> np.ndarray:
    """``L(e^{j omega dt})`` of the loop broken at ``break_at`` (the others closed)."""
    system = closed_loop(model, gains, break_at)
    return -frequency_response(system, omega_radps, model.dt)[:, 0, 0]


def _nyquist(model: GlidePathModel) -> float:
    return 0.999 * math.pi / model.dt


def _shape(basis: tuple[complex, complex], phase_margin_deg: float) -> tuple[float, float]:
    """Real ``(k1, k2)`` with ``k1 basis[0] + k2 basis[1] = exp(j (PM - 180 deg))``."""
    target = np.exp(1j * math.radians(phase_margin_deg - 180.0))
    m = np.array([[basis[0].real, basis[1].real], [basis[0].imag, basis[1].imag]])
    k1, k2 = np.linalg.solve(m, [target.real, target.imag])
    return float(k1), float(k2)


def _response(model, gains, break_at, omega) -> complex:
    return complex(loop_gain(model, gains, break_at, np.array([omega]))[0])


def lead_response(gains: AclsGains, omega_radps: float, dt: float) -> tuple[complex, complex]:
    """``(z_f / z_d, z_f_dot / z_d)`` of the DMC lead as the controller runs it, for
    ``z_d = e^{j omega t}`` with its rate from the next sample: the filter state
    ``x <- x + (1 - e^{-dt/T_p}) (z_d - x)``, ``z_f = x + (T_z/T_p) (z_d - x)``,
    ``z_f_dot = (1 - T_z/T_p) (z_d - x) / T_p + (T_z/T_p) z_d_dot``."""
    z = np.exp(1j * omega_radps * dt)
    rate = (z - 1.0) / dt
    if gains.lead_pole_s <= 0.0:
        return 1.0 + 0j, complex(rate)
    decay = math.exp(-dt / gains.lead_pole_s)
    ratio = gains.lead_zero_s / gains.lead_pole_s
    x_f = (1.0 - decay) / (z - decay)
    return complex(x_f + ratio * (1.0 - x_f)), complex(
        (1.0 - ratio) * (1.0 - x_f) / gains.lead_pole_s + ratio * rate
    )


def deck_following(model: GlidePathModel, gains: AclsGains, omega_radps: float) -> complex:
    """``(h - h_slope) / z_d`` at ``omega``: how the aircraft's height above the undisturbed
    slope follows a deck moving as ``z_d = e^{j omega t}`` (1: exactly), with the deck's rate
    taken from the prediction one step ahead and the deck term through the lead."""
    dt = model.dt
    rate = (np.exp(1j * omega_radps * dt) - 1.0) / dt
    z_f, rate_f = lead_response(gains, omega_radps, dt)
    # The plant's e_h is measured from the true deck; the controller's from z_f.
    inputs = np.array([0.0, -rate, 1.0 - z_f, rate - rate_f])
    response = frequency_response(closed_loop(model, gains, None), np.array([omega_radps]), dt)
    return complex(1.0 + response[0, 1] @ inputs)


def with_lead(gains: AclsGains, omega_d: float, ratio: float) -> AclsGains:
    """``gains`` with a lead of ``ratio`` centred on ``omega_d`` (``ratio <= 1``: none)."""
    if ratio <= 1.0:
        return gains._replace(lead_zero_s=0.0, lead_pole_s=0.0)
    root = math.sqrt(ratio)
    return gains._replace(lead_zero_s=root / omega_d, lead_pole_s=1.0 / (root * omega_d))


def _shape_loops(model: GlidePathModel, s: AclsSpec, gains: AclsGains) -> AclsGains:
    """One pass of the three loop designs, each with the other loops closed at ``gains``."""
    # 1. Flight-path loop at the elevator.
    w = s.flight_path_crossover_radps
    ratio = w / s.integral_zero_ratio
    fp_open = gains._replace(k_q=0.0, k_hdot=0.0, k_i=0.0)
    l_pi = _response(model, fp_open._replace(k_hdot=1.0, k_i=ratio), "elevator", w)
    l_q = _response(model, fp_open._replace(k_q=1.0), "elevator", w)
    k_hdot, k_q = _shape((l_pi, l_q), s.flight_path_phase_margin_deg)
    if k_q < 0.0:
        k_q, k_hdot = 0.0, 1.0 / abs(l_pi)
    gains = gains._replace(k_q=k_q, k_hdot=k_hdot, k_i=k_hdot * ratio)
    # 2. Glide-slope loop at hdot_c.
    w = s.glide_slope_crossover_radps
    k_h = 1.0 / abs(_response(model, gains._replace(k_h=1.0), "climb_command", w))
    gains = gains._replace(k_h=k_h)
    # 3. APC at the throttle.
    w = s.apc_crossover_radps
    apc_open = gains._replace(k_v=0.0, k_vi=0.0)
    l_p = _response(model, apc_open._replace(k_v=1.0), "throttle", w)
    l_i = _response(model, apc_open._replace(k_vi=1.0), "throttle", w)
    k_v, k_vi = _shape((l_p, l_i), s.apc_phase_margin_deg)
    if k_v < 0.0:
        k_v, k_vi = 0.0, 1.0 / abs(l_i)
    return gains._replace(k_v=k_v, k_vi=k_vi)


def design_acls(params, trim_point, tan_gamma_ref: float, dt: float, spec: AclsSpec,
                actuators=None) -> AclsDesign:  # fmt: skip
    """The gains of ``spec`` on the linearisation at ``trim_point`` (module docstring).

    Raises:
        ValueError: a loop misses the required margins, or the closed loop is unstable; the
            message names the loop and what to change.
    """
    model = glide_path_model(params, trim_point, tan_gamma_ref, dt, actuators)
    gains = AclsGains(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, spec.airspeed_filter_s, 0.0, 0.0)
    for _ in range(MAX_PASSES):
        previous = gains
        gains = _shape_loops(model, spec, gains)
        change = max(abs(a - b) / max(abs(b), 1e-12) for a, b in zip(gains, previous, strict=True))
        if change < 1e-10:
            break
    else:
        raise ValueError(
            "acls-pid design: the loop gains did not settle in "
            f"{MAX_PASSES} passes; separate the crossover frequencies further"
        )

    # Deck-motion compensation lead.
    wd = spec.deck_frequency_radps
    lead_ratio = 1.0
    if spec.deck_lead:
        best = minimize_scalar(
            lambda r: abs(deck_following(model, with_lead(gains, wd, r), wd) - 1.0),
            bounds=(1.0, MAX_LEAD_RATIO),
            method="bounded",
        )
        # An optimum at the bound (to the minimiser's tolerance) is no lead at all.
        lead_ratio = float(best.x) if best.x > 1.0 + 1e-3 else 1.0
    following_plain = deck_following(model, gains, wd)
    gains = with_lead(gains, wd, lead_ratio)

    margins = tuple(
        stability_margins(lambda om, b=b: loop_gain(model, gains, b, om), _nyquist(model), loop=b)
        for b in BREAK_POINTS
    )
    radius = float(np.max(np.abs(np.linalg.eigvals(closed_loop(model, gains)[0]))))
    design = AclsDesign(spec, gains, model, margins, radius, deck_following(model, gains, wd),
                        following_plain, lead_ratio)  # fmt: skip
    problems = check_design(design)
    if problems:
        raise ValueError("acls-pid design rejected: " + "; ".join(problems))
    return design


def check_design(design: AclsDesign) -> list[str]:
    """What the design misses of its requirements (empty: none)."""
    s = design.spec
    problems = []
    if not design.closed_loop_spectral_radius < 1.0:
        problems.append(
            f"the linear closed loop is unstable (spectral radius "
            f"{design.closed_loop_spectral_radius:.4f}); lower the crossover frequencies"
        )
    for m in design.margins:
        low_gm = [g for g in m.gain_margins_db if abs(g) < s.min_gain_margin_db]
        low_pm = [p for p in m.phase_margins_deg if p < s.min_phase_margin_deg]
        if low_gm or low_pm:
            problems.append(
                f"loop broken at the {m.loop}: gain margins {list(np.round(m.gain_margins_db, 1))}"
                f" dB, phase margins {list(np.round(m.phase_margins_deg, 1))} deg, required "
                f"|GM| >= {s.min_gain_margin_db} dB and PM >= {s.min_phase_margin_deg} deg; "
                "lower that loop's crossover or separate the loops further"
            )
    return problems


def design_report(design: AclsDesign) -> dict:
    """The design as plain numbers (for ``info``, logs and ``docs/baselines.md``)."""
    out = {f"gain_{k}": float(v) for k, v in design.gains._asdict().items()}
    out["lead_ratio"] = design.lead_ratio
    out.update(margins_report(design.margins))
    out["closed_loop_spectral_radius"] = design.closed_loop_spectral_radius
    for key, value in (("deck_following", design.deck_following),
                       ("deck_following_no_lead", design.deck_following_no_lead)):  # fmt: skip
        out[f"{key}_gain"] = abs(value)
        out[f"{key}_phase_deg"] = math.degrees(np.angle(value))
    return out
