"""Which handrail members an actuator pair's tension runs along."""

from __future__ import annotations

import numpy as np

__all__ = ["tendon_members"]


def tendon_members(post_x: np.ndarray, act, length_m: float) -> range:
    """Indices of the handrail members (post k to post k+1) one actuator's tension runs along."""
    n_members = len(post_x) - 1

    def member_at(x: float) -> int:
        if np.any(np.isclose(post_x, x, atol=1e-9)):
            raise ValueError(
                f"position {x} m coincides with a handrail post; an actuator must lie "
                "between two posts"
            )
        k = int(np.searchsorted(post_x, x) - 1)
        if k < 0 or k >= n_members:
            raise ValueError(
                f"position {x} m is outside the handrail (posts from {post_x[0]:.4g} "
                f"to {post_x[-1]:.4g} m)"
            )
        return k

    k_act = member_at(act.position_m)
    if act.transmission == "local":
        return range(k_act, k_act + 1)
    if act.anchors_m is None:
        return range(0, n_members)
    a, b = sorted(act.anchors_m)
    # anchor at the posts nearest to the given positions
    ia = int(np.argmin(np.abs(post_x - a)))
    ib = int(np.argmin(np.abs(post_x - b)))
    if not (ia <= k_act < ib):
        raise ValueError(
            f"anchors {act.anchors_m} m must enclose the actuator position {act.position_m} m"
        )
    return range(ia, ib)
