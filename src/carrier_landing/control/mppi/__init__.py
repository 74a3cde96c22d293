"""MPPI: information-theoretic model predictive path integral control on the shared rollout
and cost (``kernel``: one solve; ``controller``: the controller and its factory)."""

from carrier_landing.control.mppi.controller import MppiController, build_mppi

__all__ = ["MppiController", "build_mppi"]
