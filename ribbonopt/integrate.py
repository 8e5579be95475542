"""One classical Runge–Kutta step, for numpy values and CasADi symbols alike."""

from __future__ import annotations

__all__ = ["rk4_step"]


def rk4_step(f, x, h, t=0.0, dt=1.0, k1=None):
    """x + h/6 (k1 + 2 k2 + 2 k3 + k4) for ẋ = f(x, t).

    ``t`` and ``dt`` are the stage times in whatever unit ``f`` takes (e.g. a fraction of
    the sample); ``k1`` may be passed in when the caller already has f(x, t).
    """
    k1 = f(x, t) if k1 is None else k1
    k2 = f(x + h / 2 * k1, t + dt / 2)
    k3 = f(x + h / 2 * k2, t + dt / 2)
    k4 = f(x + h * k3, t + dt)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
