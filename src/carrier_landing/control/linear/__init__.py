"""Linear baselines designed on the linearisation at trim: the linearisation itself
(``linearize``), the classic ACLS loops and their design (``acls``, ``acls_design``) and the
LQI with deck preview (``lqr``) and the same LQI given parts of the truth (``lqr_bound``)."""

from carrier_landing.control.linear.acls import AclsPid, build_acls
from carrier_landing.control.linear.lqr import Lqr, build_lqr
from carrier_landing.control.linear.lqr_bound import LqrBound, build_lqr_bound

__all__ = ["AclsPid", "Lqr", "LqrBound", "build_acls", "build_lqr", "build_lqr_bound"]
