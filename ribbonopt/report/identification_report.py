"""The identification report: one self-contained HTML an engineer can sign and hand on."""

from __future__ import annotations

import math

from ribbonopt.report.html import embedded_figure, esc, linked_figure, page, table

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


def _tag(figs: dict, name: str, caption: str, fmt: str) -> str:
    """Figure ``name`` of ``figs`` (its file's bytes) in the report: embedded, or for a PDF a
    link to the file beside it."""
    from ribbonopt.io.atomic import figure_file

    if fmt == "pdf":
        return linked_figure(figure_file(name, fmt).name, caption)
    return embedded_figure(figs[name], fmt, caption)


def _record_section(i, an, pr, figs, fmt: str = "png") -> str:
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
    figs_html = "".join(_tag(figs, f"record{i}_{k}.png", f"Figure: {c}", fmt) for k, c in caps.items()
                        if f"record{i}_{k}.png" in figs)
    notes = "<p>Cleaning: " + esc("; ".join(rec.notes) or "nothing") + "</p>"
    return head + notes + tab + figs_html


def pairing_rows(an, pr, match, model_hz) -> list[list]:
    """The record against the model, one row per found mode and per model mode not found:
    found (Hz), model mode, Δf (%), MAC, verdict."""
    rows = []
    by_model = {p.model_mode: p for p in pr if p.model_mode is not None}
    checks = {c.mode: c for c in (match.checks if match is not None else ())}
    for m, p in zip(an.modes, pr):
        if p.model_mode is None:
            rows.append([f"{m.frequency_hz:.4f}", "–", "–", "–", f"not in the model: {p.reason}"])
            continue
        c = checks.get(p.model_mode)
        how = "by frequency and shape" if math.isfinite(p.mac) else "by frequency alone"
        v = f"paired {how}"
        if c is not None and not c.asked:
            v += "; not asked for (not written)"
        rows.append([f"{m.frequency_hz:.4f}", f"{p.model_mode} ({model_hz[p.model_mode - 1]:.4f} Hz)",
                     f"{100 * p.frequency_error:+.2f}", "–" if not math.isfinite(p.mac) else f"{p.mac:.2f}", v])
    for k, c in checks.items():
        if k in by_model:
            continue
        if not c.asked:
            v = "not asked for"
        elif c.resolvable:
            v = "MISSING: the record could resolve it"
        else:
            v = f"not expected: {c.why_not_resolvable}"
        rows.append(["–", f"{k} ({c.frequency_hz:.4f} Hz)", "–", "–", v])
    return rows


def _pairing_section(res) -> str:
    out = []
    for i, (an, pr, mt) in enumerate(zip(res.analyses, res.pairings, res.matches or (None,) * len(res.analyses)),
                                     start=1):
        head = f"<p>Record {i}, <code>{esc(an.record.source)}</code>: "
        if mt is not None:
            head += (("<strong>matches the model</strong>: " if mt.matches else
                      "<strong>does not match this model</strong>: ") + esc(mt.reason) + ".")
        out.append(head + "</p>" + table(["found (Hz)", "model mode", "Δf (%)", "MAC", "verdict"],
                                         pairing_rows(an, pr, mt, res.model_hz)))
    asked = ("all model modes" if res.asked_modes is None else
             "model modes " + ", ".join(str(m) for m in res.asked_modes) + " ([identification] modes or --modes)")
    return ("<p>Each record is compared with the model as a set. The modes it could resolve are those inside its "
            "band, with at least ten periods in its analysed length, two over that length apart from the next model "
            "mode, and (where the channels' deck positions are known) not at a node of every channel; only the modes "
            f"asked for count ({esc(asked)}). Fewer than half of them found, or a single mode paired by frequency "
            "alone, and the record does not match: nothing is written.</p>" + "".join(out))


def _parameter_rows(res) -> list[list]:
    rows = []
    for q in res.parameters:
        prior = f"{q.prior:.6g}" + (f" ± {q.prior_sd:.3g}" if math.isfinite(q.prior_sd) else " (none)")
        status = "identified" if q.identified else f"NOT identified ({q.why_not_identified}): kept at its prior"
        rows.append([q.name, prior, f"{q.posterior:.6g}", _ci(q.ci95, 1, 6),
                     "–" if not math.isfinite(q.narrowing) else f"{q.narrowing:.2f}", status, f"{q.written:.6g}"])
    return rows


def identification_html(res, figs: dict, updated_toml: str | None = None, figure_format: str = "png") -> str:
    """The report; ``figs``: name.png → the bytes of that figure's file in ``figure_format``
    (png, svg embedded; pdf linked), the files the stage writes beside it, each drawn once;
    ``updated_toml``: the identified file's text as written (default: as if beside the original)."""
    p = res.problem
    secs = []
    if res.refused:
        secs.append(("Refused: a record does not match this model", "<div class='warn'><p>"
                     + "".join(f"<code>{esc(an.record.source)}</code> does not match: {esc(mt.reason)}.<br>"
                               for an, mt in zip(res.analyses, res.matches) if not mt.matches)
                     + f"</p><p>No identified problem file (<code>{esc(p.name)}_identified.toml</code>) was written; "
                       "this report and identification.json say why. Remove the record, or ask for the modes it "
                       "shows (<code>--modes</code>).</p></div>"))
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
        used = set(fit.used_modes) if fit.used_modes else set(range(1, fit.measured_hz.size + 1))
        written_hz = [res.model_hz[j] if j < len(res.model_hz) else math.nan for j in fit.paired_modes]
        mode_rows = [[i + 1, fit.mode_types[i], f"{fit.measured_hz[i]:.3f}", f"{fit.initial_hz[i]:.3f}",
                      f"{fit.fitted_hz[i]:.3f}", f"{written_hz[i]:.3f}", f"{fit.initial_residual_percent[i]:+.2f}",
                      f"{fit.residual_percent[i]:+.2f}", f"{100 * (written_hz[i] / fit.measured_hz[i] - 1):+.2f}",
                      "yes" if i + 1 in used else "no"]
                     for i in range(fit.measured_hz.size)]
        if fit.has_priors:
            unc = (f"The problem's values are Gaussian priors (the spreads of [identification.priors]); the frequency "
                   f"residuals are weighted by ±{100 * fit.frequency_sd:g} % (frequency_sd_percent). 95 % posterior "
                   "intervals from the stacked Jacobian"
                   + (f", widened by √{fit.covariance_scale:.3g} where the residuals exceed that spread (Student t "
                      f"with {len(used)} degrees of freedom)" if fit.covariance_scale > 1 else "") + ". ")
        else:
            unc = ("95 % intervals from the Jacobian and the residual variance (Student t with "
                   f"{max(0, len(used) - len(fit.parameters))} degrees of freedom). ")
        method = ("<p>Nonlinear least squares on the relative frequency residuals, Jacobian from the symbolic model "
                  "(implicit differentiation of the sagged equilibrium and eigenvalue derivatives), bounds by a trust-region "
                  "reflective solver. " + esc(unc) + "A parameter whose interval includes 0 or reaches further than "
                  "±50 % of its value is not identified: it keeps its prior in the identified problem, the others are "
                  "refitted with it held there (the 'written' column), and only the identified ones' intervals are "
                  f"declared as [tuning] plant uncertainty. Modes paired by type and tracked by MAC. Measured data: "
                  f"{esc(meas.source)}.</p>")
        decl = ("<p>Declared in the identified problem's [tuning]: " + esc(", ".join(
            f"{k} = [{v[0]:.6g}, {v[1]:.6g}]" for k, v in res.declared.items())) + ".</p>") if res.declared else \
            "<p>No plant uncertainty declared from the fit.</p>"
        secs.append(("Stiffness from natural frequencies", method +
                     table(["parameter", "prior ± sd", "posterior", "95 % interval", "posterior/prior width", "status",
                            "written"], _parameter_rows(res)) + decl +
                     f"<p>Condition number of the scaled Jacobian: {fit.condition_number:.3g}. "
                     f"Solver: {fit.iterations} residual evaluations, {'converged' if fit.converged else 'NOT converged'}.</p>" +
                     table(["mode", "type", "measured (Hz)", "model start (Hz)", "posterior (Hz)", "written (Hz)",
                            "start (%)", "posterior (%)", "written (%)", "in fit"], mode_rows) +
                     "".join(_tag(figs, k, c, figure_format) for k, c in (("frequencies.png", "Figure: measured and model frequencies"),
                                                                 ("correlation.png", "Figure: correlation of the fitted parameters"))
                             if k in figs)))
    for i, (an, pr) in enumerate(zip(res.analyses, res.pairings), start=1):
        secs.append((f"Record {i}: modes found", _record_section(i, an, pr, figs, figure_format)))
    if res.analyses:
        secs.append(("Pairing with the model", _pairing_section(res)))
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
                     (_tag(figs, "damping_estimates.png", "Figure: damping estimates per record and combined", figure_format)
                      if "damping_estimates.png" in figs else "")))
    if res.rejected_damping:
        rows = [[k, f"{100 * v['zeta']:.3f}", _ci(v["ci95"], 100, 3), v["why_not_written"]]
                for k, v in res.rejected_damping.items()]
        secs.append(("Damping estimates not written", "<p>A damping whose 95 % interval includes 0 or reaches further "
                     "than ±50 % of its value is never written; the problem's value stays.</p>"
                     + table(["model mode", "ζ (%)", "ζ 95 % (%)", "why"], rows)))
    if res.refused:
        secs.append(("Updated problem file", "<p>Not written: a record does not match this model.</p>"))
    else:
        secs.append(("Updated problem file",
                     f"<pre>{esc(res.updated_toml if updated_toml is None else updated_toml)}</pre>"))
    return page(f"Parameter identification: {p.name}", secs, subtitle=f"Problem file {p.source_file}.")
