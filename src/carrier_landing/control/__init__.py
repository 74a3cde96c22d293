"""Control: the framework every controller shares and one sub-package per family.

The framework: the NMPC problem (``problem``: cost and constraints), the ``Controller``
protocol and its observation (``interface``), the registry that names the controllers
(``registry``), the rollout of sampled controls shared by the sampling controllers
(``rollout``), what they share besides (``sampling``) and the trim hold (``hold``). The
families (``capf``, ``mppi``, ``gradient``, ``linear``) import the framework and never each
other.
"""
