"""Gradient NMPC on the same model and problem through CasADi: IPOPT to convergence and the
real-time iteration (``nmpc``), and the non-causal oracle bound, IPOPT given the true future
(``oracle``)."""

from carrier_landing.control.gradient.nmpc import GradientNMPC, build_ipopt_nmpc, build_rti_nmpc
from carrier_landing.control.gradient.oracle import OracleNMPC, build_oracle

__all__ = ["GradientNMPC", "OracleNMPC", "build_ipopt_nmpc", "build_oracle", "build_rti_nmpc"]
