"""Start points of the joint solve: each channel scanned alone, on its own loop.

With the other gains at zero, channel j is the single loop (b_j, w_j), so the single
loop's batched continuation (:func:`ribbonopt.control.loop.evaluate.evaluate_batch`) scans
its (variant, sign, low-pass, delay, gain) on a few scenarios: the best ζ_j that keeps
every non-target mode above its floor, at gains within a 1/c share of the force range.
A channel of another structure is scanned with its stages at their starting values
(:func:`~ribbonopt.control.tuner.structures.structure_base`), its corner, delay and gain swept.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ribbonopt import interrupt
from ribbonopt.control.loop.evaluate import PlantBank, evaluate_batch
from ribbonopt.control.multimode.structure import Channel
from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.control.tuner.nlp import force_amplitude_N

__all__ = ["ChannelStart", "scan_channel"]

SCAN_LOWPASS = 4
SCAN_DELAYS = 16
SCAN_GAINS = 6


@dataclass(frozen=True)
class ChannelStart:
    """One channel's scan (:func:`scan_channel`): the best admissible channel, its mode's worst ζ on
    the scan's scenarios with this channel alone, and how many designs were tried."""

    channel: Channel
    zeta: float  # worst ζ of its mode on the scan's scenarios, this channel alone
    designs: int  # how many the scan tried


def scan_channel(bank: PlantBank, mode_index: int, floors: np.ndarray, f_share_N: float, omega: np.ndarray,
                 variants, highpass_hz: float, Ts: float, gain_bounds, delay_bounds, lowpass_bounds,
                 reference_hz: float, design_acc: float, structure=None) -> ChannelStart | None:
    """``bank`` the channel's single loop on the scan scenarios, ``omega`` (S,) its mode's ω
    there; ``floors`` per mode (−inf: free); ``structure`` a
    :class:`~ribbonopt.control.tuner.structures.StructureBase` (None: today's). None when no
    design of the scan is admissible."""
    live = np.isfinite(floors)[None, :] & bank.coupled
    best, tried = None, 0
    period = 2 * np.pi / float(omega.min())
    delays = np.linspace(delay_bounds[0], min(delay_bounds[1], delay_bounds[0] + period), SCAN_DELAYS)
    for variant in variants:
        for sign in (-1.0, 1.0):
            base = ControllerParams((1.0,), 0.0, highpass_hz, 1.0, variant=variant, reference_hz=reference_hz,
                                    signs=(sign,), sample_time_s=Ts)
            if structure is not None:
                base = structure.apply(base)
            G, D, L = [], [], []
            for lp in np.geomspace(*lowpass_bounds, SCAN_LOWPASS):
                unit = float(np.max(force_amplitude_N(base.with_(lowpass_hz=float(lp)), omega, design_acc)))
                g_hi = min(gain_bounds[1], f_share_N / unit)
                if g_hi <= 0:
                    continue
                g_lo = max(gain_bounds[0], 0.05 * g_hi, 1e-9)
                for tau in delays:
                    for g in np.geomspace(g_lo, g_hi, SCAN_GAINS):
                        G.append(g), D.append(tau), L.append(lp)
            if not G:
                continue
            interrupt.check()
            tried += len(G)
            ev = evaluate_batch(bank, base, G, D, L, steps=4, newton=3, refinements=0)
            marg = np.where(live[None], ev.zeta - floors[None, None, :], np.inf).min(axis=(1, 2))
            zj = np.where(ev.converged.all(axis=(1, 2)) & (marg >= 0), ev.zeta[:, :, mode_index].min(axis=1), -np.inf)
            i = int(np.argmax(zj))
            if np.isfinite(zj[i]) and (best is None or zj[i] > best[0]):
                best = (float(zj[i]), Channel(mode_index + 1, float(G[i]), float(D[i]), float(L[i]), variant, sign,
                                              reference_hz, base.lowpass_kind, base.lowpass_args, base.stages))
    return None if best is None else ChannelStart(best[1], best[0], tried)
