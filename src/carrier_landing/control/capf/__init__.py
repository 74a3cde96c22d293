"""CAPF-NMPC: NMPC by constraint-aware particle filtering (paper Section 4, Algorithm 1).

``kernel`` is one solve of Algorithm 1 (the code that runs); ``ffbsm`` its backward
smoother; ``types`` its settings, inputs, workspace and diagnostics; ``controller`` the
:class:`~carrier_landing.control.interface.Controller` around it and the factories of
``capf-improved`` and ``capf``.
"""

from carrier_landing.control.capf.controller import (
    CapfController,
    build_capf_settings,
    build_improved_capf,
    build_traditional_capf,
)

__all__ = ["CapfController", "build_capf_settings", "build_improved_capf", "build_traditional_capf"]
