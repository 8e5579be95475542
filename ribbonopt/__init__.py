"""ribbonopt: model-based active vibration control design for stress ribbon footbridges."""

from ribbonopt.errors import ProblemError

__all__ = ["ProblemError", "__version__"]
__version__ = "0.1.0"
