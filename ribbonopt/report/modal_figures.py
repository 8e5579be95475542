"""Figures of a modal bridge's simulation: the inertial actuators' stroke and force."""

from __future__ import annotations

from ribbonopt.report.figure import subplots

__all__ = ["inertial_actuator_figure"]


def inertial_actuator_figure(res, problem):
    """The controlled run's (else the only run's) stroke and coil force per actuator, with
    the limits the simulation holds them to."""
    r = res.runs[-1]
    a = problem.inertial
    t = r.series.t_s
    fig, (a1, a2) = subplots(2, 1, figsize=(8, 5), sharex=True)
    (slo, shi), (clo, _), (flo, _) = res.slices["stroke"], res.slices["command"], res.slices["coil_force"]
    for j, act in enumerate(problem.actuators[:shi - slo]):
        a1.plot(t, 1e3 * r.series.y[:, slo + j], lw=0.6, label=f"{act.name}: peak {1e3 * r.metrics['peak_stroke_m']:.1f} mm"
                if j == 0 else act.name)
        a2.plot(t, r.series.y[:, clo + j], lw=0.5, ls="--", label=f"{act.name} command")
        a2.plot(t, r.series.y[:, flo + j], lw=0.6, label=f"{act.name} coil force")
    for s in (1, -1):
        a1.axhline(s * 1e3 * a.stroke_limit_m, color="k", lw=0.6, ls=":")
        a2.axhline(s * a.force_limit_N, color="k", lw=0.6, ls=":")
    a1.set_ylabel(f"stroke (mm), {r.label}")
    a1.legend(loc="upper right", fontsize=7)
    a2.set_ylabel("force (N)")
    a2.set_xlabel("time (s)")
    a2.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    return fig
