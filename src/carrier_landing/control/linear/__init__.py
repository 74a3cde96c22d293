"""Linear baselines designed on the linearisation at trim: the linearisation itself
(``linearize``), the classic ACLS loops and their design (``acls``, ``acls_design``) and the
LQI with deck preview (``lqr``)."""

from carrier_landing.control.linear.acls import AclsPid, build_acls
from carrier_landing.control.linear.lqr import Lqr, build_lqr

__all__ = ["AclsPid", "Lqr", "build_acls", "build_lqr"]
