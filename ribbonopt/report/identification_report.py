"""The identification report: one self-contained HTML an engineer can sign and hand on."""

from __future__ import annotations

import math

from ribbonopt.report.html import esc, figure_tag, page, table

__all__ = ["identification_html", "identification_figures"]


def identification_figures(res) -> dict:
    """name.png → Figure, for every figure of the report."""
    from ribbonopt.report.identification_figures import (amplitude_figure, correlation_figure, decay_figure,
                                                         estimates_figure, frequency_figure, spectrum_figure,
                                                         stabilisation_figure)

    figs = {}
    if res.frequency_fit is not None:
        figs["frequencies.png"] = frequency_figure(res.frequency_fit)
        if len(res.frequency_fit.parameters) > 1:
            figs["correlation.png"] = correlation_figure(res.frequency_fit)
    for i, (an, pr) in enumerate(zip(res.analyses, res.pairings), start=1):
        figs[f"record{i}_spectrum.png"] = spectrum_figure(an, res.model_hz, pr)
        figs[f"record{i}_stabilisation.png"] = stabilisation_figure(an)
        d = decay_figure(an) if an.method == "decay" else None
        if d is not None:
            figs[f"record{i}_decays.png"] = d
        a = amplitude_figure(an) if an.method == "decay" else None
        if a is not None:
            figs[f"record{i}_amplitude.png"] = a
    if res.modal_damping:
        figs["damping_estimates.png"] = estimates_figure(res)
    return figs


def _ci(ci, scale=1.0, digits=4) -> str:
    lo, hi = ci
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return "–"
    return f"[{scale * lo:.{digits}g}, {scale * hi:.{digits}g}]"


def _kind_words(an) -> str:
    """The record's kind, where it was told from, and the figures that told it."""
    exc = an.excitation
    what = {"hammer": f"hammer test, {len(exc.onsets)} impact(s) at " + ", ".join(f"{t:.3f} s" for t in exc.times_s)
                      + " (peaks " + ", ".join(f"{p:.3g}" for p in exc.peaks_m_per_s2) + " m/s²)",
            "release": "free decay after a release" + (f" at {exc.times_s[0]:.2f} s" if exc.onsets else ""),
            "forced": "forced vibration (sustained excitation)",
            "ambient": "ambient (operational) record: no free decay"}.get(an.kind, an.kind)
    cls = an.classification
    if cls is None:
        return what
    fs = an.record.sample_rate_hz
    free = "; ".join(f"{a:.2f}–{b:.2f} s" for a, b in cls.free_s(fs)) or "none"
    return (f"{what}; kind {'given (--kind)' if cls.source == 'given' else 'told from the signal'}: {cls.reason}. "
            f"Free vibration (where decay estimates may come from): {free}")


def _other(m) -> str:
    o = m.other
    if not o or o.get("zeta") is None:
        return "–"
    return f"{o['method']}: {o['frequency_hz']:.4f} / {100 * o['zeta']:.3f}"


def _record_section(i, an, pr, figs) -> str:
    rec = an.record
    kind = _kind_words(an)
    method = {"decay": "decay analysis: per mode, channel and free stretch, the paper's log decrement and a damped-sine "
                       "fit in the mode's own band and window",
              "ssi": f"SSI-cov (intervals from {an.ssi.blocks} blocks of the record) with FDD as a second opinion",
              "fdd": "FDD half-power bandwidth"}[an.method]
    if len(an.methods) > 1:
        method += ("; both analyses ran (decay on the free stretches, SSI-cov on the whole record), per mode the one "
                   "the record's kind calls for is used and the other's figure shown beside it")
    head = (f"<p><code>{esc(rec.source)}</code> ({esc(rec.format or 'synthetic')}): {esc(kind)}. Band "
            f"{an.band_hz[0]:g}–{an.band_hz[1]:g} Hz; {esc(method)}."
            + (f" Noise floor in each mode's band taken from {esc(an.noise_source)}." if an.noise_source else "")
            + "</p>")
    rows = []
    for k, (m, p) in enumerate(zip(an.modes, pr), start=1):
        rows.append([k, f"{m.frequency_hz:.4f}", _ci(m.frequency_ci95_hz, 1, 6),
                     "–" if not m.estimated else f"{100 * m.zeta:.3f}", _ci(m.zeta_ci95, 100, 3),
                     m.method + (" (SSI only)" if m.ssi_only else ""), _other(m), m.reason or "–",
                     "–" if m.ssi is None else f"{m.ssi.frequency_hz:.4f} / {100 * m.ssi.zeta:.3f}",
                     "–" if m.fdd_hz is None else f"{m.fdd_hz:.4f}",
                     "yes" if (m.amplitude is not None and (m.amplitude.frequency_drifts or m.amplitude.zeta_drifts)) else "no",
                     "unpaired" if p.model_mode is None else f"mode {p.model_mode}", p.reason, m.problem or "ok"])
    tab = table(["#", "f (Hz)", "f 95 %", "ζ (%)", "ζ 95 % (%)", "estimator", "other method f / ζ (%)", "why this one",
                 "SSI f / ζ (%)", "FDD f", "drifts",
                 "model", "pairing", "status"], rows)
    caps = {"spectrum": "Singular values of the spectral matrix (all channels): FDD peaks (triangles), the modes found "
                        "(dashed: red paired with a model mode, orange not in the model), the model's modes (dotted), "
                        "mains lines (dash-dot).",
            "stabilisation": "SSI-cov stabilisation diagram: poles per model order, stable ones circled, selected modes "
                             "as red lines; the first singular value behind it.",
            "decays": "Each mode's band-passed decay in the channel that carried it best: the band and window analysed "
                      "(shaded) and the fitted envelope.",
            "amplitude": "Frequency and damping in sliding six-period windows against amplitude; where they drift the "
                         "reported interval (shaded) is widened to cover the drift."}
    figs_html = "".join(figure_tag(figs[f"record{i}_{k}.png"], f"Figure: {c}") for k, c in caps.items()
                        if f"record{i}_{k}.png" in figs)
    notes = "<p>Cleaning: " + esc("; ".join(rec.notes) or "nothing") + "</p>"
    return head + notes + tab + figs_html


def identification_html(res, figs: dict, updated_toml: str | None = None) -> str:
    """The report; ``updated_toml``: the identified file's text as written (default: as if
    beside the original)."""
    p = res.problem
    secs = []
    secs.append(("What was identified", f"<p>Problem <code>{esc(p.source_file)}</code> ({esc(p.description)}). "
                 "Stiffness parameters are fitted to measured natural frequencies. Modes are found in each record "
                 "(all channels together), estimated, and only then paired with the model's; the updated problem file "
                 f"<code>{esc(p.name)}_identified.toml</code> carries the fitted stiffness and the damping of the "
                 "paired modes to the later stages.</p>"))
    if res.missing:
        secs.append(("Not identified", "<div class='warn'><ul>" + "".join(f"<li>{esc(m)}</li>" for m in res.missing)
                     + "</ul></div>"))
    secs.append(("Warnings", "<div class='warn'><ul>" + "".join(f"<li>{esc(w)}</li>" for w in res.warnings) + "</ul></div>"
                 if res.warnings else "<div class='ok'>None.</div>"))
    if res.analyses:
        rows = [[r.source, r.format or "–", ", ".join(r.channels), ", ".join(r.units_in), r.t_s.size,
                 f"{r.sample_rate_hz:.6g}", f"{r.duration_s:.4g}"] for r in res.records]
        secs.append(("Data provenance", table(["file", "format", "channels", "units in file", "samples", "rate (Hz)",
                                               "duration (s)"], rows)))
    fit = res.frequency_fit
    if fit is not None:
        meas = p.measurement(fit.configuration)
        rows = [[k, f"{s:.6g}", f"{v:.6g}", f"[{lo:.6g}, {hi:.6g}]", f"{100 * sd / abs(v):.2g} %" if v else "–"]
                for k, s, v, (lo, hi), sd in zip(fit.parameters, fit.start, fit.values, fit.ci95, fit.std)]
        mode_rows = [[i + 1, fit.mode_types[i], f"{fit.measured_hz[i]:.3f}", f"{fit.initial_hz[i]:.3f}",
                      f"{fit.fitted_hz[i]:.3f}", f"{fit.initial_residual_percent[i]:+.2f}", f"{fit.residual_percent[i]:+.2f}",
                      "yes" if (p.identification.modes is None or i + 1 in p.identification.modes) else "no"]
                     for i in range(fit.measured_hz.size)]
        method = ("<p>Nonlinear least squares on the relative frequency residuals, Jacobian from the symbolic model "
                  "(implicit differentiation of the sagged equilibrium and eigenvalue derivatives), bounds by a trust-region "
                  "reflective solver. 95 % intervals from the Jacobian and the residual variance (Student t with "
                  f"{max(0, (len(p.identification.modes or fit.measured_hz)) - len(fit.parameters))} degrees of freedom). "
                  f"Modes paired by type and tracked by MAC. Measured data: {esc(meas.source)}.</p>")
        secs.append(("Stiffness from natural frequencies", method +
                     table(["parameter", "start", "fitted", "95 % interval", "rel. std"], rows) +
                     f"<p>Condition number of the scaled Jacobian: {fit.condition_number:.3g}. "
                     f"Solver: {fit.iterations} residual evaluations, {'converged' if fit.converged else 'NOT converged'}.</p>" +
                     table(["mode", "type", "measured (Hz)", "model start (Hz)", "model fitted (Hz)", "start (%)",
                            "fitted (%)", "in fit"], mode_rows) +
                     "".join(figure_tag(figs[k], c) for k, c in (("frequencies.png", "Figure: measured and model frequencies"),
                                                                 ("correlation.png", "Figure: correlation of the fitted parameters"))
                             if k in figs)))
    for i, (an, pr) in enumerate(zip(res.analyses, res.pairings), start=1):
        secs.append((f"Record {i}: modes found", _record_section(i, an, pr, figs)))
    if res.unpaired:
        rows = [[u.source, f"{u.mode.frequency_hz:.4f}", "–" if not math.isfinite(u.mode.zeta) else f"{100 * u.mode.zeta:.3f}",
                 ", ".join(f"{v:+.2f}" for v in u.mode.shape), u.reason] for u in res.unpaired]
        secs.append(("Modes not in the model (unpaired, not written into the problem file)",
                     table(["record", "f (Hz)", "ζ (%)", "shape at the channels", "why unpaired"], rows)))
    if res.modal_damping:
        comb = [[k, f"{v['frequency_hz']:.4f}", _ci(v["frequency_ci95_hz"], 1, 6), f"{100 * v['zeta']:.3f}",
                 _ci(v["ci95"], 100, 3), v["estimates"], ", ".join(v["methods"])] for k, v in res.modal_damping.items()]
        secs.append(("Modal damping written into the problem file",
                     "<p>Per model mode, the inverse-variance mean over the records of the paired estimates.</p>" +
                     table(["model mode", "f (Hz)", "f 95 %", "ζ (%)", "ζ 95 % (%)", "records", "estimators"], comb) +
                     (figure_tag(figs["damping_estimates.png"], "Figure: damping estimates per record and combined")
                      if "damping_estimates.png" in figs else "")))
    secs.append(("Updated problem file", f"<pre>{esc(res.updated_toml if updated_toml is None else updated_toml)}</pre>"))
    return page(f"Parameter identification: {p.name}", secs, subtitle=f"Problem file {p.source_file}.")
