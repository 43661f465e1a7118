"""Linear models: symbolic/numeric state space (statespace.py), exact ZOH stepping (zoh.py), the
modulated linear models of the modal structure (modulated.py) and their compiled kernels (jitted.py).

Only the state-space names are imported here: zoh.py needs scipy.linalg (0.1-0.2 s to import),
which a node stepping a modulated model never uses; import it from `windtwin.linear.zoh`.
"""

from windtwin.linear.statespace import NumericStateSpace, StateSpace, parameter_values

__all__ = ["StateSpace", "NumericStateSpace", "parameter_values"]
