"""``ribbonopt model PROBLEM.toml``: operating point, modes, participation, state space."""

from __future__ import annotations

from ribbonopt.cli.common import add_common, add_figure_format, console, emit_json, problem_results, results_path

__all__ = ["register", "run"]


def register(sub) -> None:
    p = sub.add_parser("model", help="build the plate-chain model: sag, modes, actuator participation")
    p.add_argument("problem", help="problem file (TOML)")
    p.add_argument("--scenario", help="pedestrian scenario by name (default: the first one)")
    add_figure_format(p)
    add_common(p)
    p.set_defaults(run=run)


def run(args) -> int:
    from ribbonopt.problem.loader import load_problem
    from ribbonopt.stages.model import write_model

    problem = load_problem(args.problem)
    out = problem_results(args, problem)
    res = write_model(problem, out, args.scenario, figures=args.figure_format)
    if args.json:
        emit_json(res.to_json())
    else:
        _print_table(res, out, args.figure_format)
    return 0


def _print_table(res, out, fmt: str) -> None:
    from rich.table import Table

    cmp = res.comparison()
    t = Table(title=f"{res.problem.name} — scenario {res.scenario.name!r}")
    for c in ("mode", "type", "model (Hz)"):
        t.add_column(c, justify="right" if c != "type" else "left")
    if cmp:
        t.add_column(f"{cmp['configuration']} (Hz)", justify="right")
        t.add_column("deviation", justify="right")
    t.add_column("modal mass (kg)", justify="right")
    t.add_column("ζ (%)", justify="right")
    names = [a.name for a in res.problem.actuators]
    for n in names:
        t.add_column(f"Γ {n} (N/N)", justify="right")
    m = res.modes
    for i, f in enumerate(m.frequencies_hz):
        row = [str(i + 1), m.types[i], f"{f:.3f}"]
        if cmp:
            if i < len(cmp["values_hz"]):
                row += [f"{cmp['values_hz'][i]:.2f}", f"{cmp['deviation_percent'][i]:+.1f} %"]
            else:
                row += ["–", "–"]
        row += [f"{m.modal_masses_kg[i]:.0f}", f"{100 * res.damping_ratios[i]:.2f}"]
        row += [f"{m.participation[i, j]:+.3f}" for j in range(len(names))]
        t.add_row(*row)
    c = console()
    c.print(t)
    if res.op is not None:
        c.print(f"midspan sag {res.op.midspan_sag_m:.4f} m, horizontal force {res.op.horizontal_force_N / 1e3:.1f} kN, "
                f"chain shortening {1e3 * res.op.shortening_m:.2f} mm")
    else:
        c.print(f"modal bridge: {res.modes.shapes.shape[1]} retained modes ({res.problem.bridge.source or 'no source given'})")
    c.print(f"wrote {out / 'model.json'} and {out / f'mode_shapes.{fmt}'}")
