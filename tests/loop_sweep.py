"""The margins of a discrete loop by a dense numpy sweep of its frequency response: the
independent check of the linear baselines' published margins (``test_acls.py``,
``test_lqr.py``)."""

from __future__ import annotations

import math

import numpy as np


def sweep_margins(loop, dt: float, points: int = 20000):
    """Margins of a python-control loop sampled at ``dt`` (linear interpolation between grid
    points up to just below Nyquist): every phase margin (deg), every gain margin (dB) and
    the smallest ``|1 + L|``."""
    omega = np.geomspace(1e-3, 0.999 * math.pi / dt, points)
    response = np.asarray(loop(np.exp(1j * omega * dt))).ravel()
    pms, gms = [], []
    mag = np.abs(response) - 1.0
    for i in np.nonzero(np.diff(np.sign(mag)))[0]:
        f = mag[i] / (mag[i] - mag[i + 1])
        value = response[i] + f * (response[i + 1] - response[i])
        pms.append(math.degrees(np.angle(value)) % 360.0 - 180.0)
    imag = response.imag
    for i in np.nonzero(np.diff(np.sign(imag)))[0]:
        f = imag[i] / (imag[i] - imag[i + 1])
        value = response[i] + f * (response[i + 1] - response[i])
        if value.real < 0:
            gms.append(-20 * math.log10(abs(value)))
    return np.array(pms), np.array(gms), float(np.min(np.abs(1 + response)))
