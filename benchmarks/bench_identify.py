"""Identification speed (issue 13), both sides in the same run, alternating.

* ``ribbonopt identify --no-figures`` on a 12 s × 3 channel × 7.3 kHz hammer record
  (LabVIEW .lvm) and on a 10 min × 3 channel × 200 Hz ambient record (CSV): the stage
  in-process (read, find, estimate, pair; target ≤ 3 s each) and the whole command as a
  subprocess (its Python start and imports measured separately beside it).
* SSI-cov against pyOMA2's SSI-cov on the ambient record at the same block rows (60)
  and orders (2 … 80): poles of every order and the stabilisation check; target ≥ 3×.
* A 600 000 × 3 CSV (semicolon, decimal comma): ≤ 2 s and ≤ 100 MB, pandas' read_csv
  of the same file beside it.
* A monitoring export (issue 33): 12 min × 4 channels (g, µm/m, kN, deg) × 100 Hz with
  an ISO 8601 time column, read and cleaned (every channel named, so all four are
  converted and cleaned) within 2× of ``pandas.read_csv(..., parse_dates=[0])`` on the
  same file, which only parses it.
* The stiffness fit of prestress and bearing stiffness to 7 frequencies, with its
  intervals; target < 1 s. Beside it the plain way to the same answer: scipy's
  least_squares with a finite-difference Jacobian, each frequency from the model stage,
  and the covariance at the optimum (the two fits' values are compared).
"""

from __future__ import annotations

import importlib.util
import logging
import os
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

os.environ.setdefault("TQDM_DISABLE", "1")  # pyOMA2's progress bars

from benchmarks.common import Row, alternate, spread
from ribbonopt.identify.frequencies import fit_frequencies
from ribbonopt.identify.records import read_record, read_records
from ribbonopt.identify.ssi import ssi_cov
from ribbonopt.identify.stage import identify
from ribbonopt.labdata.accuracy import ambient_case, hammer_case, small_system
from ribbonopt.labdata.files import write_record
from ribbonopt.labdata.monitoring import monitoring_record, write_monitoring
from ribbonopt.model.analysis import build_chain
from ribbonopt.model.chain import nominal_parameters
from ribbonopt.problem.loader import load_problem

ROOT = Path(__file__).parents[1]
PROBLEM = ROOT / "problems" / "tub_setup_a.toml"


def _command(record: Path, out: Path) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "ribbonopt.cli.main", "identify", str(PROBLEM), "--record", str(record),
                    "--no-figures", "--results", str(out)], capture_output=True, check=False)
    return time.perf_counter() - t0


def _imports() -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import ribbonopt.identify.stage, ribbonopt.problem.loader"], check=True)
    return time.perf_counter() - t0


def _pyoma(y, fs, br, ordmax):
    logging.getLogger("pyoma2").setLevel(logging.ERROR)
    from pyoma2.algorithms import SSI
    from pyoma2.setup import SingleSetup

    ss = SingleSetup(y, fs=fs)
    alg = SSI(name="ssicov", method="cov", br=br, ordmax=ordmax, step=2)
    ss.add_algorithms(alg)
    ss.run_by_name("ssicov")
    return alg.result


def run(smoke: bool = False) -> list[Row]:
    """``smoke``: the hammer record and a 20 000-row CSV once each; no ambient record, no pyOMA2."""
    rows = []
    problem = load_problem(PROBLEM)
    s = small_system()
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        hammer = hammer_case(s, 20, 0)
        fh = write_record(d / "hammer.lvm", hammer.t_s, hammer.data, hammer.channels, "lvm-comma-one")
        amb = ambient_case(s, 20, 0)
        fa = write_record(d / "ambient.csv", amb.t_s, amb.data, amb.channels, "csv-semicolon-decimal-comma")
        imp = statistics.median(_imports() for _ in range(1 if smoke else 3))
        cases = [("hammer 12 s × 3 ch × 7.3 kHz (.lvm)", fh), ("ambient 10 min × 3 ch × 200 Hz (CSV)", fa)]
        for name, f in cases[:1] if smoke else cases:
            stage, cmd = alternate(lambda: identify(problem, [f]), lambda: _command(f, d / "out"), repeat=1 if smoke else 3)
            st, cm = statistics.median(stage), statistics.median(cmd)
            rows.append(Row(f"identify stage, {name} ({spread(stage)} s)", st, "s", cm,
                            f"the whole command, {spread(cmd)} s; Python start + imports alone {imp:.2f} s", "≤ 3 s",
                            st <= 3.0))
        # SSI-cov against pyOMA2, same block rows and orders
        y = np.column_stack([amb.channel(c) for c in amb.channels])
        if not smoke and importlib.util.find_spec("pyoma2") is None:
            rows.append(Row("SSI-cov vs pyOMA2 (not installed: pip install pyoma-2)", float("nan"), "s", None, "", "≥ 3×",
                            None))
        elif not smoke:
            ours, peer = alternate(lambda: ssi_cov(y, 200.0, band_hz=(0.5, 40.0), block_rows=60, orders=range(2, 81, 2),
                                                   blocks=0),
                                   lambda: _pyoma(y, 200.0, 60, 80), repeat=3)
            o, p = statistics.median(ours), statistics.median(peer)
            rows.append(Row(f"SSI-cov, 120 000 × 3, 60 block rows, orders 2–80 ({spread(ours)} s)", o, "s", p,
                            f"pyOMA2 SSI-cov, {spread(peer)} s", "≥ 3×", p / o >= 3.0))
        # large CSV
        n = 20_000 if smoke else 600_000
        t = np.arange(n) / 7300.0
        big = write_record(d / "big.csv", t, np.column_stack([np.sin(2 * np.pi * f * t) for f in (1.0, 2.0, 3.0)]),
                           ["a", "b", "c"], "csv-semicolon-decimal-comma")
        tracemalloc.start()
        read_record(big)
        peak = tracemalloc.get_traced_memory()[1] / 1e6
        tracemalloc.stop()
        try:
            import pandas as pd

            baseline = lambda: pd.read_csv(big, sep=";", decimal=",", comment="#")  # noqa: E731
            what = "pandas.read_csv"
        except ImportError:
            baseline, what = (lambda: np.genfromtxt(big, delimiter=";", skip_header=2)), "np.genfromtxt (no pandas)"
        ours, base = alternate(lambda: read_record(big), baseline, repeat=1 if smoke else 3)
        o = statistics.median(ours)
        rows.append(Row(f"read {n:,} × 3 CSV, decimal comma ({spread(ours)} s)", o, "s", statistics.median(base),
                        f"{what}, {spread(base)} s", "≤ 2 s", o <= 2.0))
        rows.append(Row("  … peak memory of that read (tracemalloc)", peak, "MB", None, "", "≤ 100 MB", peak <= 100))
        rows += _monitoring(d, smoke)
    chain = build_chain(problem)
    p0 = nominal_parameters(problem.bridge)
    meas = np.asarray(problem.measurement("bridge_without_railing").values_hz)
    u0, m0 = np.array([600.0]), np.zeros(3 * chain.layout.n_plates)
    fits = {}

    def ours():
        fits["ours"] = fit_frequencies(chain, p0, u0, m0, meas)

    def plain():
        fits["plain"] = _plain_fit(chain, p0, u0, m0, meas, fits["ours"].paired_modes)

    ours()  # the pairing the plain fit takes (by index here: the seven lowest, in order)
    t_ours, t_plain = alternate(ours, plain, repeat=1 if smoke else 3)
    diff = float(np.max(np.abs(fits["plain"] / fits["ours"].values - 1)))
    rows.append(Row(f"stiffness fit, P and k to 7 frequencies, with intervals ({spread(t_ours)} s)",
                    statistics.median(t_ours), "s", statistics.median(t_plain),
                    f"least_squares with a 2-point Jacobian on the model stage, {spread(t_plain)} s; "
                    f"the two agree to {diff:.1e}", "< 1 s", statistics.median(t_ours) < 1.0))
    return rows


def _monitoring(d: Path, smoke: bool) -> list[Row]:
    """The monitoring export read and cleaned, against pandas parsing it (same file, alternating)."""
    minutes = 1 if smoke else 12
    mon = monitoring_record(duration_s=60.0 * minutes, fs=100.0, seed=0)
    f = write_monitoring(d / "monitoring.csv", mon, time="iso-t", dialect="comma")
    names = [c[0] for c in mon.columns]
    what = f"monitoring export, {minutes} min × 4 ch × 100 Hz, ISO time column, read and cleaned"
    try:
        import pandas as pd
    except ImportError:
        return [Row(f"{what} (pandas not installed)", float("nan"), "s", None, "", "≤ 2× pandas", None)]
    cpu = {"ours": [], "pandas": []}

    def timed(key, fn):
        def run():
            c0 = time.process_time()
            fn()
            cpu[key].append(time.process_time() - c0)
        return run

    ours, base = alternate(timed("ours", lambda: read_records(f, channels=names)),
                           timed("pandas", lambda: pd.read_csv(f, parse_dates=[0])), repeat=1 if smoke else 7)
    o, b = statistics.median(ours), statistics.median(base)
    co, cb = statistics.median(cpu["ours"]), statistics.median(cpu["pandas"])
    return [Row(f"{what} ({spread(ours)} s)", o, "s", b, f"pandas.read_csv(parse_dates=[0]), {spread(base)} s",
                "≤ 2× pandas", o <= 2.0 * b),
            # the same calls in CPU time: what a loaded machine's waiting leaves out (not judged)
            Row(f"  … the same in CPU time ({spread(cpu['ours'])} s)", co, "s", cb,
                f"pandas, {spread(cpu['pandas'])} s", "", None)]


def _plain_fit(chain, p0, u0, m0, meas, paired):
    """The same fit the plain way: scipy least_squares (trf) on the relative residuals,
    each model frequency from the model stage (equilibrium, linearisation, modes), the
    Jacobian by finite differences, and the covariance s²(JᵀJ)⁻¹ at the optimum."""
    from scipy.optimize import least_squares

    from ribbonopt.model.equilibrium import operating_point
    from ribbonopt.model.linear import linearise, modal_analysis

    idx = [0, 1]

    def residual(th):
        p = p0.copy()
        p[idx] = th
        f = modal_analysis(linearise(chain, operating_point(chain, p, m0, u0))).frequencies_hz
        return f[list(paired)] / meas - 1

    r = least_squares(residual, p0[idx], jac="2-point", x_scale=p0[idx], method="trf", xtol=1e-12, ftol=1e-12,
                      gtol=1e-12)
    dof = max(1, meas.size - len(idx))
    np.linalg.inv(r.jac.T @ r.jac) * float(r.fun @ r.fun) / dof  # the intervals ours reports
    return r.x
