"""The identification report: one self-contained HTML an engineer can hand on."""

from __future__ import annotations

from ribbonopt.report.html import esc, figure_tag, page, table

__all__ = ["identification_html", "identification_figures"]


def identification_figures(res) -> dict:
    from ribbonopt.report.identification_figures import correlation_figure, decay_figure, estimates_figure, frequency_figure

    figs = {}
    if res.frequency_fit is not None:
        figs["frequencies.png"] = frequency_figure(res.frequency_fit)
        if len(res.frequency_fit.parameters) > 1:
            figs["correlation.png"] = correlation_figure(res.frequency_fit)
    recs = {r.source: r for r in res.records}
    for i, ch in enumerate(res.damping):
        figs[f"decay_{i + 1}_{ch.channel}.png"] = decay_figure(recs[ch.source], ch)
    if res.damping:
        figs["damping_estimates.png"] = estimates_figure(res)
    return figs


def identification_html(res, figs: dict) -> str:
    p = res.problem
    secs = []
    secs.append(("What was identified", f"<p>Problem <code>{esc(p.source_file)}</code> ({esc(p.description)}). "
                 "Stiffness parameters are fitted to measured natural frequencies; modal damping and frequencies are "
                 "estimated from free-decay records. The updated problem file "
                 f"<code>{esc(p.name)}_identified.toml</code> carries both to the later stages.</p>"))
    if res.warnings:
        secs.append(("Warnings", "<div class='warn'><ul>" + "".join(f"<li>{esc(w)}</li>" for w in res.warnings) + "</ul></div>"))
    else:
        secs.append(("Warnings", "<div class='ok'>None.</div>"))
    if res.records:
        rows = [[r.source, ", ".join(r.channels), ", ".join(r.units_in), r.t_s.size, f"{r.sample_rate_hz:.6g}",
                 f"{r.duration_s:.4g}", "; ".join(r.notes) or "nothing"] for r in res.records]
        secs.append(("Data provenance", table(["file", "channels", "units in file", "samples", "rate (Hz)", "duration (s)",
                                               "cleaning"], rows)))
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
                     "".join(figure_tag(figs[k], c) for k, c in (("frequencies.png", "measured and model frequencies"),
                                                                 ("correlation.png", "correlation of the fitted parameters"))
                             if k in figs)))
    if res.damping:
        rows = []
        for ch in res.damping:
            for m in ch.modes:
                ld, ft = m.log_decrement, m.fit
                rows.append([f"{ch.source} / {ch.channel}", m.mode, f"{m.peak_hz:.3f}",
                             "–" if ft is None else f"{ft.frequency_hz:.4f} [{ft.frequency_ci95_hz[0]:.4f}, {ft.frequency_ci95_hz[1]:.4f}]",
                             "–" if ft is None else f"{100 * ft.zeta:.3f} [{100 * ft.zeta_ci95[0]:.3f}, {100 * ft.zeta_ci95[1]:.3f}]",
                             "–" if ld is None else f"{100 * ld.zeta:.3f} [{100 * ld.zeta_ci95[0]:.3f}, {100 * ld.zeta_ci95[1]:.3f}]",
                             "–" if (ft or ld) is None else f"{(ft or ld).window_s[0]:.2f}–{(ft or ld).window_s[1]:.2f}",
                             m.problem or "ok"])
        comb = [[k, f"{v['frequency_hz']:.4f}", f"{100 * v['zeta']:.3f}", f"[{100 * v['ci95'][0]:.3f}, {100 * v['ci95'][1]:.3f}]",
                 v["estimates"]] for k, v in res.modal_damping.items()]
        method = ("<p>Per channel, the modes of the model that stand out of the spectrum are analysed twice: "
                  "(a) the paper's method — band-pass around the mode, logarithmic decrement Λ of the peaks "
                  "(amplitude-weighted straight-line fit of ln|peak|), ζ = Λ/2π; (b) a nonlinear least-squares fit of "
                  "a sum of damped sinusoids (all detected modes at once) to the low-passed record, with a covariance "
                  "robust to correlated residuals (Newey–West). The window starts after the impact or release and ends "
                  "where the mode's envelope sinks to three times the noise in its band.</p>")
        secs.append(("Damping from free-decay records", method +
                     table(["record / channel", "mode", "peak (Hz)", "f fit (Hz) [95 %]", "ζ fit (%) [95 %]",
                            "ζ log-dec (%) [95 %]", "window (s)", "status"], rows) +
                     "<p>Combined per mode (inverse-variance mean of the fits):</p>" +
                     table(["mode", "f (Hz)", "ζ (%)", "95 % interval (%)", "estimates"], comb) +
                     "".join(figure_tag(v, k) for k, v in figs.items() if k.startswith("decay_") or k == "damping_estimates.png")))
    secs.append(("Updated problem file", f"<pre>{esc(res.updated_toml)}</pre>"))
    return page(f"Parameter identification: {p.name}", secs, subtitle=f"Problem file {p.source_file}.")
