"""ribbonopt: model-based active vibration control design for stress ribbon footbridges.

``import ribbonopt as ro`` gives the Python API (:mod:`ribbonopt.api`): ``ro.load_problem``,
``ro.analyse``, ``ro.identify``, ``ro.tune``, ``ro.tuned_controller``, ``ro.simulate``,
``ro.read_tuning``, ``ro.export``, ``ro.control_loops``, ``ro.write_mat``: plain functions,
listed in ``__all__`` (so ``dir(ro)`` and tab completion show them). :mod:`ribbonopt.api`
imports the heavy layers (CasADi, cvxpy) inside each function, so ``import ribbonopt``
stays light.

Two API functions share their names with subpackages (``ribbonopt.identify``,
``ribbonopt.simulate``). Python binds a subpackage to its parent's attribute only when the
subpackage is first loaded, so both are loaded here, before the functions are bound over
them: ``ro.identify`` is then the function for good, whatever is imported later, and the
packages stay reachable by every ``from ribbonopt.identify... import`` and through
``sys.modules`` (docs/python-api.md, "Names").
"""

from ribbonopt import identify, simulate  # noqa: F401  (the subpackages, loaded before the functions replace them)
from ribbonopt.api import (analyse, control_loops, export, identify, load_problem, read_tuning, simulate, tune,
                           tuned_controller, write_mat)
from ribbonopt.errors import DesignGoalError, ProblemError
from ribbonopt.version import __version__

__all__ = ["ProblemError", "DesignGoalError", "__version__", "load_problem", "analyse", "identify", "tune",
           "tuned_controller", "read_tuning", "simulate", "export", "control_loops", "write_mat"]
