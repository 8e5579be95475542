"""The design report's controller section for several target modes (``loop.kind =
"multimode"``): the channels of the typed controller, each target mode's worst case
against the open loop, and the checks the joint tuner ran (held-out scenarios, the full
eigenvalue check, the continuous loop with its exact delays, the saturation certificate)."""

from __future__ import annotations

from ribbonopt.report.html import esc, table

__all__ = ["multimode_controller_section"]


def _weight(w: float) -> str:
    # a weight that is zero by symmetry comes out of the solve as 1e-16: print it as 0
    return f"{0.0 if abs(w) < 1e-12 else w:+.3g}"


def _at(per_mode: list, mode: int):
    """tuning.json's per-mode lists hold every mode of the model, mode m at m − 1."""
    return per_mode[mode - 1] if 0 < mode <= len(per_mode) else None


def _pct(x) -> str:
    return "–" if x is None else f"{100 * x:.2f} %"


def multimode_controller_section(controller, tun: dict, img, folder) -> tuple[str, str]:
    """(title, html) of the section; ``controller`` the typed
    :class:`~ribbonopt.control.controller.Controller` (one channel per target mode),
    ``tun`` the figures tuning.json reports, ``img`` the report's figure embedder."""
    wc = tun.get("worst_case") or {}
    targets = (tun.get("loop") or {}).get("target_modes", [])
    channels = table(
        ["channel", "target mode", "gain (N s/m)", "sign", "delay (ms)", "filter", "modal filter (per sensor)",
         "force distribution (per pair)"],
        [[j + 1, c.mode, f"{c.params.gains_Ns_per_m[0]:.0f}", f"{c.params.signs[0]:+.0f}",
          f"{1e3 * c.params.delay_s:.1f}", f"{c.params.variant}, {c.params.highpass_hz:g}–{c.params.lowpass_hz:.3g} Hz"
          + ("" if c.params.default_filter else f", {c.params.structure}"),
          ", ".join(map(_weight, c.modal_filter)), ", ".join(map(_weight, c.force_distribution))]
         for j, c in enumerate(controller.channels)])
    per_mode = wc.get("per_mode") or []
    worst_sc = wc.get("worst_scenario_per_mode") or []
    ol = wc.get("open_loop_per_mode") or []
    ho = tun.get("heldout") or {}
    ho_modes = ho.get("worst_per_mode") or []
    modes = table(["target mode", "open loop, worst", "tuned, worst (design scenarios)", "its scenario",
                   "held-out scenarios, worst"],
                  [[m, _pct(_at(ol, m)), _pct(_at(per_mode, m)), _at(worst_sc, m) or "–", _pct(_at(ho_modes, m))]
                   for m in targets])
    full, cont, cert = tun.get("full_eigenvalue_check") or {}, tun.get("continuous_check") or {}, tun.get("certificate") or {}
    checks = table(["check", "result"], [
        ["held-out scenarios", (f"{ho['count']}: floors {'hold' if ho.get('floors_hold') else 'VIOLATED'} "
                                f"(least margin {100 * ho['least_floor_margin']:+.3f} pp), largest force "
                                f"{100 * ho['largest_force_ratio']:.0f} % of a pair's range") if ho else "not checked"],
        ["full eigenvalue check", (f"{full['scenarios']} scenarios, spectral radius {full['spectral_radius']:.6f} "
                                   f"({'stable' if full.get('stable') else 'UNSTABLE'}), ζ within "
                                   f"{100 * full['zeta_difference']:.2g} pp of the tuner's") if full else "not run"],
        ["continuous loop, exact delays", ("ζ " + ", ".join(f"{100 * m['zeta_continuous']:.2f} %" for m in cont["modes"])
                                           + f" (discrete design: " + ", ".join(f"{100 * m['zeta_discrete']:.2f} %"
                                                                                for m in cont["modes"]) + ")")
         if cont.get("modes") else "not run"],
        ["saturation certificate", esc(cert.get("message", "not computed"))],
        ["what binds", esc("; ".join(tun.get("binding") or []) or "–")],
    ])
    html = (f"<p>One channel per target mode ({', '.join(map(str, targets))}), tuned jointly "
            f"(docs/multimode.md); the objective is the smallest weighted worst-case ζ of the target modes, "
            f"{_pct(wc.get('objective'))}.</p>"
            + channels + modes + checks
            + img(folder / "damping_per_mode.png", "damping of every mode in every design scenario")
            + img(folder / "pareto.png", "worst-case ζ₁ against worst-case ζ₂: the Pareto front"))
    return "The tuned controller (several target modes) and its checks", html
