"""``ribbonopt identify PROBLEM.toml [--record FILE ...]``: fit the model to measurements."""

from __future__ import annotations

from ribbonopt.cli.common import add_figure_format, figures_arg, add_common, console, emit_json, number_in, problem_results, results_path, progress_console, progress_off

__all__ = ["register"]


def _methods():
    from ribbonopt.problem.schema import IDENTIFICATION_METHODS

    return IDENTIFICATION_METHODS


def _kinds():
    # the schema's copy, not identify.classify.KINDS: that module pulls in scipy.signal,
    # about 1.0 s of the 1.6 s `ribbonopt --help` took (tests/test_cli_startup.py keeps them equal)
    from ribbonopt.problem.schema import IDENTIFICATION_KINDS

    return IDENTIFICATION_KINDS


def _formats() -> str:
    from ribbonopt.identify.readers import formats_summary

    return formats_summary()


def register(sub) -> None:
    p = sub.add_parser("identify", help="fit stiffness to measured frequencies and damping to free-decay records")
    p.add_argument("problem")
    p.add_argument("--record", "--decay", dest="decay", nargs="+", default=[], metavar="FILE",
                   help=f"measurement records: hammer, release, forced or ambient ({_formats()})")
    p.add_argument("--band", metavar="LOW:HIGH", type=_band,
                   help="band (Hz) the modes are looked for in (default: [identification] band_hz, 0.5:40)")
    p.add_argument("--method", choices=_methods(),
                   help="decay analysis, SSI-cov, or auto: both where both apply, per mode the one the record's kind calls for "
                        "(default: [identification])")
    p.add_argument("--kind", choices=_kinds(),
                   help="record kind: told from the signal (auto), or hammer, release, forced, ambient "
                        "(default: [identification] kind, else auto)")
    p.add_argument("--configuration", help="measured frequencies to fit (default: [identification] or compare_with)")
    p.add_argument("--channel", help="analyse only this channel of each record (any quantity: a strain, force or "
                                     "inclination channel is analysed by SSI)")
    p.add_argument("--units", type=_units, metavar="U,U,…",
                   help="the unit of every column, time first, for text records without a header line (s,g,g,g)")
    p.add_argument("--resample", action="store_true", default=None,
                   help="interpolate jittered time stamps onto a uniform grid and over gaps of up to 5 samples "
                        "(default: [identification] resample; otherwise the samples are taken as uniform)")
    p.add_argument("--modes", metavar="LIST",
                   help="the modes to identify, like 1,2,3 or 1-3: the measured frequencies fitted and the model modes "
                        "whose damping is written (default: [identification] modes, else all)")
    p.add_argument("--no-figures", action="store_true", help="write no figures (the JSON results only; faster)")
    add_figure_format(p)
    p.add_argument("--synthetic-decay", metavar="OUT.csv",
                   help="instead: write a synthetic free-decay record of the problem's model (60 s, 3 channels) and stop")
    p.add_argument("--snr", type=number_in(-20, 200), default=30.0, help="signal-to-noise ratio (dB) of --synthetic-decay")
    p.add_argument("--seed", type=number_in(0, 2**63 - 1, integer=True), default=0, help="noise seed of --synthetic-decay")
    add_common(p)
    p.set_defaults(run=run)


def run(args) -> int:
    from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    from ribbonopt.io.atomic import json_safe
    from ribbonopt.problem.loader import load_problem
    from ribbonopt.stages.identify import write_identification

    from ribbonopt.identify.stage import parse_modes

    problem = load_problem(args.problem)
    modes = None if args.modes is None else parse_modes(args.modes)
    if args.synthetic_decay:
        return _write_synthetic(problem, args)
    con = console()
    folder = problem_results(args, problem)
    with Progress(SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn(), console=progress_console(),
                  transient=True, disable=progress_off(args)) as prog:
        task = prog.add_task("identification", total=None)
        res = write_identification(problem, folder, args.decay, figures=figures_arg(args),
                                   progress=lambda s: prog.update(task, description=s), configuration=args.configuration,
                                   channel=args.channel, band_hz=args.band, method=args.method, units=args.units,
                                   resample=args.resample, modes=modes, kind=args.kind)
    out = folder / "identification"
    js = json_safe(res.to_json())
    if args.json:
        emit_json(js)
        return _missing(res)
    from rich.markup import escape
    from rich.table import Table

    from ribbonopt.io.names import printable

    fit = res.frequency_fit
    if fit is not None:
        t = Table(title=f"stiffness fitted to '{fit.configuration}' (priors: the problem's values)")
        for c in ("parameter", "prior", "posterior", "95 % interval", "identified", "written"):
            t.add_column(c, justify="left" if c == "parameter" else "right")
        for q in res.parameters:
            t.add_row(q.name, f"{q.prior:.5g}", f"{q.posterior:.5g}", f"[{q.ci95[0]:.5g}, {q.ci95[1]:.5g}]",
                      "yes" if q.identified else "[yellow]no: prior kept[/yellow]", f"{q.written:.5g}")
        con.print(t)
        con.print("residuals (model − measured, %): " + ", ".join(f"{r:+.2f}" for r in fit.residual_percent))
    for an, pr, mt in zip(res.analyses, res.pairings, res.matches):
        t = Table(title=f"{escape(printable(an.record.source, 300))}: {an.kind} record, {an.method} analysis, "
                        f"{an.band_hz[0]:g}–{an.band_hz[1]:g} Hz")
        for c in ("f (Hz)", "95 % interval", "ζ (%)", "95 % interval", "method", "model mode"):
            t.add_column(c, justify="right")
        for m, p in zip(an.modes, pr):
            zeta = "–" if not m.estimated else f"{100 * m.zeta:.3f}"
            zci = "–" if not m.estimated else f"[{100 * m.zeta_ci95[0]:.3f}, {100 * m.zeta_ci95[1]:.3f}]"
            t.add_row(f"{m.frequency_hz:.4f}", f"[{m.frequency_ci95_hz[0]:.4f}, {m.frequency_ci95_hz[1]:.4f}]", zeta, zci,
                      m.method, "unpaired" if p.model_mode is None else str(p.model_mode))
        con.print(t)
        if an.classification is not None:
            con.print(f"  kind: {an.kind} ({'given' if an.classification.source == 'given' else 'from the signal'}): "
                      f"{escape(an.classification.reason)}")
        con.print(("matches the model: " if mt.matches else "[red]does not match this model[/red]: ")
                  + escape(mt.reason))
    if res.modal_damping:
        t = Table(title="modal damping written into the problem file")
        for c in ("mode", "f (Hz)", "ζ (%)", "95 % interval", "estimates"):
            t.add_column(c, justify="right")
        for k, v in res.modal_damping.items():
            t.add_row(str(k), f"{v['frequency_hz']:.4f}", f"{100 * v['zeta']:.3f}",
                      f"[{100 * v['ci95'][0]:.3f}, {100 * v['ci95'][1]:.3f}]", str(v["estimates"]))
        con.print(t)
    for w in res.warnings:
        con.print(f"[yellow]warning[/yellow]: {escape(printable(w, 2000))}")
    if res.refused:
        con.print(f"wrote {escape(str(out))}: the report and identification.json only, no identified problem file")
    else:
        con.print(f"wrote {escape(str(out))}")
    return _missing(res)


def _missing(res) -> int:
    if not res.missing:
        return 0
    import sys

    for m in res.missing:
        print(f"ribbonopt identify: {m}", file=sys.stderr)
    return 1


def _units(text: str):
    import argparse

    units = [u.strip() for u in text.split(",")]
    if len(units) < 2 or any(not u for u in units):
        raise argparse.ArgumentTypeError(f"{text!r} is not a list of units, time first (for example s,g,g,g)")
    return units


def _band(text: str):
    import argparse

    try:
        lo, hi = (float(v) for v in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not LOW:HIGH in Hz (for example 0.5:40)") from None
    if not (0 < lo < hi < 1e5):
        raise argparse.ArgumentTypeError(f"{text!r}: need 0 < LOW < HIGH (Hz)")
    return (lo, hi)


def _write_synthetic(problem, args) -> int:
    import io

    import numpy as np

    from ribbonopt.errors import ProblemError
    from ribbonopt.labdata.release import add_noise, synthetic_decay
    from ribbonopt.io.atomic import write_text

    if not (-20 <= args.snr <= 120):
        raise ProblemError(f"value {args.snr:g} dB is outside -20 to 120 dB", key="--snr")
    L = problem.bridge.length_m
    sd = synthetic_decay(problem, positions_m=(0.25 * L, 0.5 * L, 0.75 * L))
    y = add_noise(sd.data, args.snr, np.random.default_rng(args.seed))
    buf = io.StringIO()
    np.savetxt(buf, np.column_stack([sd.t_s, y]), delimiter=",", fmt="%.9g",
               header="time [s]," + ",".join(f"{c} [m/s^2]" for c in sd.channels), comments="")
    write_text(args.synthetic_decay, buf.getvalue())
    console().print(f"wrote {args.synthetic_decay}: {sd.t_s.size} samples × {len(sd.channels)} channels, "
                    f"SNR {args.snr:g} dB, model modes " + ", ".join(f"{f:.3f}" for f in sd.true_hz[:4]) + " … Hz")
    return 0
