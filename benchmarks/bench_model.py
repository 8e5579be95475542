"""Build + operating point + modes for N = 8 … 128 plates (issue: foundation).

Baseline, the same work: the textbook symbolic route, M = ∂²T/∂q̇², ∇V and K = ∂²V/∂q²
formed by CasADi from the full energy expressions, Newton on ∇V = 0 for the sag, and
the modes of (K, M); same N, same run, the two sides alternating (medians with
min–max), and the two routes' frequencies compared. At N = 128 the textbook route takes
minutes, so it runs once there, between two of ours.
"""

from __future__ import annotations

import statistics
import time

import casadi as ca
import numpy as np

from benchmarks.common import Row, alternate, spread
from ribbonopt.model.chain import nominal_parameters, plate_chain
from ribbonopt.model.equilibrium import operating_point
from ribbonopt.model.linear import linearise, modal_analysis
from ribbonopt.model.pedestrians import no_pedestrians
from ribbonopt.problem.schema import ActuatorSpec, BridgeSpec, HandrailSpec, SensorSpec

TARGETS_MS = {8: 20.0, 64: 300.0}
#: issue 39: so many times faster than the textbook route, same run, alternating
TARGET_RATIOS = {8: 2.0, 64: 5.0}


def _bridge(n: int) -> BridgeSpec:
    L, m = 13.04 / n, 4336.0 / n
    return BridgeSpec((L,) * n, (m,) * n, (m * (L * L + 0.01) / 12,) * n, 0.1, 3e5, 7.356e6)


def _pipeline(n: int):
    b = _bridge(n)
    ch = plate_chain(b, HandrailSpec(1.0), (ActuatorSpec("mid", 6.52),), (SensorSpec("acc", 6.52),))
    op = operating_point(ch, nominal_parameters(b), no_pedestrians(ch.layout))
    return modal_analysis(linearise(ch, op))


def _textbook(n: int):
    """The same work by the textbook route: M = ∂²T/∂q̇² and ∇V, K = ∂²V/∂q² formed
    symbolically from the energies, the sagged equilibrium by Newton on ∇V = 0, and the
    modes of (K, M) by LAPACK."""
    import scipy.linalg as sla

    ch = plate_chain(_bridge(n), HandrailSpec(1.0))
    q, qd = ca.SX.sym("q", n - 1), ca.SX.sym("qd", n - 1)
    p = nominal_parameters(ch.bridge)
    T = ch.kinetic(q, qd, p, np.zeros(3 * n))
    V = ch.potential(q, ca.SX(0, 1), p, np.zeros(3 * n))
    grad = ca.gradient(V, q)
    f = ca.Function("textbook", [q, qd], [ca.jacobian(ca.gradient(T, qd), qd), grad, ca.jacobian(grad, q)])
    x = np.zeros(n - 1)
    for _ in range(50):
        M, g, K = (np.asarray(a) for a in f(x, np.zeros(n - 1)))
        dx = np.linalg.solve(K, -g.ravel())
        x += dx
        if np.linalg.norm(dx) < 1e-13 * max(1.0, np.linalg.norm(x)):
            break
    M, _, K = (np.asarray(a) for a in f(x, np.zeros(n - 1)))
    return np.sqrt(sla.eigh(K, M, eigvals_only=True)) / (2 * np.pi)


def run(smoke: bool = False) -> list[Row]:
    rows = []
    times = {}
    sizes = (8, 16) if smoke else (8, 16, 32, 64, 128)
    agree = 0.0
    for n in sizes:
        _pipeline(n)  # warm caches of CasADi's first use
        reps = 1 if smoke else 3
        if n <= 64:
            ours, theirs = alternate(lambda: _pipeline(n), lambda: _textbook(n), repeat=reps)
            times[n], base = statistics.median(ours), statistics.median(theirs)
            label = f"{spread([1e3 * t for t in ours])} ms"
            # the same answer: the first 10 frequencies of both routes (the chain's include the
            # handrail's and actuator's terms, zero here; the textbook's are of the bare energies)
            f_ours = _pipeline(n).frequencies_hz[:10]
            f_text = _textbook(n)[:10]
            agree = max(agree, float(np.max(np.abs(f_ours / f_text - 1))))
        else:  # N=128: the textbook route takes minutes: once, between two of ours
            t0 = time.perf_counter()
            _pipeline(n)
            ours = [time.perf_counter() - t0]
            t0 = time.perf_counter()
            _textbook(n)
            base = time.perf_counter() - t0
            t0 = time.perf_counter()
            _pipeline(n)
            ours.append(time.perf_counter() - t0)
            times[n], label = statistics.median(ours), f"{spread([1e3 * t for t in ours])} ms; textbook once"
        target, need = TARGETS_MS.get(n), TARGET_RATIOS.get(n)
        text = ([f"< {target:g} ms"] if target else []) + ([f"≥ {need:g}× the textbook"] if need else [])
        rows.append(Row(
            figure=f"model build+equilibrium+modes, N={n} ({label})",
            value=1e3 * times[n], unit="ms",
            baseline=None if base is None else 1e3 * base,
            baseline_what="textbook ∂²T/∂q̇², ∇V, ∂²V/∂q², Newton, eigh",
            target=", ".join(text),
            met=None if not text else bool((target is None or 1e3 * times[n] < target)
                                           and (need is None or base / times[n] >= need)),
        ))
    rows.append(Row("  largest frequency difference between the two routes, modes 1–10", agree, "", target="< 1e-9",
                    met=bool(agree < 1e-9)))
    if smoke:
        return rows
    slope = np.polyfit(np.log([16, 32, 64, 128]), np.log([times[n] for n in (16, 32, 64, 128)]), 1)[0]
    rows.append(Row("model growth exponent (N=16..128)", float(slope), "", target="<= 2", met=bool(slope <= 2.0)))
    return rows
