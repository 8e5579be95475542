"""ribbonopt: model-based active vibration control design for stress ribbon footbridges.

``import ribbonopt as ro`` gives the Python API (:mod:`ribbonopt.api`): ``ro.load_problem``,
``ro.analyse``, ``ro.identify``, ``ro.tune``, ``ro.tuned_controller``, ``ro.simulate``,
``ro.read_tuning``, ``ro.export``, ``ro.control_loops``, ``ro.write_mat``. They are
imported on first use, so ``import ribbonopt`` stays light; ``dir(ro)`` and tab
completion list them all the same.
"""

from ribbonopt.errors import DesignGoalError, ProblemError

from ribbonopt.version import __version__
_API = ("load_problem", "analyse", "identify", "tune", "tuned_controller", "read_tuning", "simulate", "export",
        "control_loops", "write_mat")
__all__ = ["ProblemError", "DesignGoalError", "__version__", *_API]


def __getattr__(name):
    if name in _API:
        from ribbonopt import api

        return getattr(api, name)
    raise AttributeError(f"module 'ribbonopt' has no attribute {name!r}")


def __dir__():
    return sorted({*globals(), *_API})
