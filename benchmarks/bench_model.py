"""Build + operating point + modes for N = 8 … 128 plates (issue: foundation).

Baseline: the textbook symbolic route, M = ∂²T/∂q̇² and the Hessian of V formed by
CasADi on the full kinetic energy expression, same N, same run, the two sides
alternating (medians with min–max). At N = 128 the textbook route takes minutes, so
that size has no baseline; the growth exponent over N = 16 … 128 stands in for it.
"""

from __future__ import annotations

import statistics

import casadi as ca
import numpy as np

from benchmarks.common import Row, alternate, best_time_s, spread
from ribbonopt.model.chain import nominal_parameters, plate_chain
from ribbonopt.model.equilibrium import operating_point
from ribbonopt.model.linear import linearise, modal_analysis
from ribbonopt.model.pedestrians import no_pedestrians
from ribbonopt.problem.schema import ActuatorSpec, BridgeSpec, HandrailSpec, SensorSpec

TARGETS_MS = {8: 20.0, 64: 300.0}


def _bridge(n: int) -> BridgeSpec:
    L, m = 13.04 / n, 4336.0 / n
    return BridgeSpec((L,) * n, (m,) * n, (m * (L * L + 0.01) / 12,) * n, 0.1, 3e5, 7.356e6)


def _pipeline(n: int):
    b = _bridge(n)
    ch = plate_chain(b, HandrailSpec(1.0), (ActuatorSpec("mid", 6.52),), (SensorSpec("acc", 6.52),))
    op = operating_point(ch, nominal_parameters(b), no_pedestrians(ch.layout))
    return modal_analysis(linearise(ch, op))


def _textbook(n: int):
    ch = plate_chain(_bridge(n), HandrailSpec(1.0))
    q, qd = ca.SX.sym("q", n - 1), ca.SX.sym("qd", n - 1)
    p = nominal_parameters(ch.bridge)
    T = ch.kinetic(q, qd, p, np.zeros(3 * n))
    V = ch.potential(q, ca.SX(0, 1), p, np.zeros(3 * n))
    M = ca.jacobian(ca.gradient(T, qd), qd)
    K = ca.hessian(V, q)[0]
    return ca.Function("textbook", [q, qd], [M, K])


def run(smoke: bool = False) -> list[Row]:
    rows = []
    times = {}
    sizes = (8, 16) if smoke else (8, 16, 32, 64, 128)
    for n in sizes:
        _pipeline(n)  # warm caches of CasADi's first use
        reps = 1 if smoke else 3
        if n <= 64:
            ours, theirs = alternate(lambda: _pipeline(n), lambda: _textbook(n), repeat=reps)
            times[n], base = statistics.median(ours), statistics.median(theirs)
            label = f"{spread([1e3 * t for t in ours])} ms"
        else:  # N=128: the textbook route takes minutes
            times[n], base, label = best_time_s(lambda: _pipeline(n), repeat=reps), None, "best of 3"
        target = TARGETS_MS.get(n)
        rows.append(Row(
            figure=f"model build+equilibrium+modes, N={n} ({label})",
            value=1e3 * times[n], unit="ms",
            baseline=None if base is None else 1e3 * base,
            baseline_what="chain + textbook ∂²T/∂q̇², ∂²V/∂q²",
            target=f"< {target:g} ms" if target else "",
            met=None if target is None else 1e3 * times[n] < target,
        ))
    if smoke:
        return rows
    slope = np.polyfit(np.log([16, 32, 64, 128]), np.log([times[n] for n in (16, 32, 64, 128)]), 1)[0]
    rows.append(Row("model growth exponent (N=16..128)", float(slope), "", target="<= 2", met=slope <= 2.0))
    return rows
