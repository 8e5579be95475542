"""pyOMA2's SSI-cov as a peer (test-only): the modes it finds in a record.

Its automatic selection: the "Magalhaes" hierarchical clustering of all poles (distance
in frequency and MAC); a cluster is a mode when it holds poles from at least 75 % of
the model orders (pyOMA2 clusters noise poles too, in smaller clusters).
"""

from __future__ import annotations

import logging
import os

import numpy as np

os.environ.setdefault("TQDM_DISABLE", "1")  # pyOMA2's progress bars


def pyoma_ssi_modes(y: np.ndarray, fs: float, *, block_rows: int, max_order: int, band_hz, min_fraction: float = 0.75):
    pytest_import = __import__("pytest")
    pytest_import.importorskip("pyoma2")
    logging.getLogger("pyoma2").setLevel(logging.ERROR)
    from pyoma2.algorithms import SSI
    from pyoma2.algorithms.data.run_params import Clustering
    from pyoma2.setup import SingleSetup

    ss = SingleSetup(np.asarray(y, float), fs=fs)
    alg = SSI(name="ssicov", method="cov", br=block_rows, ordmax=max_order, step=2)
    ss.add_algorithms(alg)
    ss.run_by_name("ssicov")
    alg.add_clustering(Clustering(name="auto", quick="Magalhaes", freqlim=tuple(band_hz)))
    alg.run_clustering("auto")
    cr = alg.result.clustering_results["auto"]
    orders = max_order // 2
    out = []
    for lab in np.unique(cr.labels[cr.labels >= 0]):
        sel = cr.labels == lab
        if len(np.unique(cr.order_fl[sel])) >= min_fraction * orders:
            out.append((float(np.median(cr.Fn_fl[sel])), float(np.median(cr.Xi_fl[sel]))))
    return sorted(out)
