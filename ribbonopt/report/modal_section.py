"""The design report's sections for a bridge given by its modes and inertial actuators:
the bridge, the actuator, and the HiVoSS comfort question for TC1–TC3 in steady state."""

from __future__ import annotations

from ribbonopt.report.html import esc, table
from ribbonopt.simulate.modal_comfort import TRAFFIC_CLASSES_CHECKED, hivoss_comfort

__all__ = ["modal_bridge_section", "inertial_actuator_section", "hivoss_steady_state_section",
           "inertial_run_cell"]

def modal_bridge_section(problem, model: dict, figure) -> tuple[str, str]:
    b = problem.bridge
    rows = [[i + 1, t, f"{f:.3f}", f"{mm:.0f}", f"{100 * z:.2f}"] for i, (f, t, mm, z) in
            enumerate(zip(model.get("frequencies_hz", []), model.get("mode_types", []),
                          model.get("modal_masses_kg", []), model.get("damping_ratios", [])))]
    return ("The bridge and its model", (
        f"<p>{esc(problem.description)}</p>"
        f"<p>Given by its {b.mode_count} retained modes (docs/modal-bridge.md): span {b.length_m:.2f} m, "
        f"{len(b.stations_m)} stations, shapes between them by {esc(b.interpolation.replace('_', ' '))}; "
        f"source: {esc(b.source or 'not stated')}. Modal masses of unit-peak shapes. "
        f"Problem file <code>{esc(problem.source_file)}</code>.</p>"
        + table(["mode", "type", "frequency (Hz)", "modal mass (kg)", "damping (%)"], rows)
        + figure("mode_shapes.png")))


def inertial_actuator_section(problem) -> tuple[str, str]:
    a = problem.inertial
    where = ", ".join(f"{esc(x.name)} at {x.position_m:g} m" for x in problem.actuators)
    return ("The actuator", (
        f"<p>Inertial (proof-mass) actuators, a point force on the deck each: {where}. The controller's output is "
        "the coil force command (N), through the controller's stroke limiter and clipped at the coil's limit; "
        "beyond the stroke the mass meets its end stops (the simulation; the tuner's plant is linear).</p>"
        + table(["quantity", "value"], [
            ["moving mass", f"{a.moving_mass_kg:g} kg"],
            ["suspension", f"{a.suspension_frequency_hz:g} Hz, ζ {100 * a.suspension_damping_ratio:g} %"],
            ["force constant", f"{a.force_constant_N_per_A:g} N/A"],
            ["amplifier", f"{a.amplifier_bandwidth_hz:g} Hz, latency {1e3 * a.latency_s:g} ms"],
            ["stroke limit", f"±{1e3 * a.stroke_limit_m:g} mm"],
            ["force limit", f"±{a.force_limit_N:g} N ({a.current_limit_A:.1f} A)"],
            ["stroke limiter", (f"from {100 * a.stroke_limiter_start_fraction:g} % of the stroke (predicted peak) "
                                f"blending into a {a.stroke_limiter_brake_fraction * a.force_limit_N:g} N brake, "
                                f"the brake alone from {100 * a.stroke_limiter_end_fraction:g} %"
                                if a.stroke_limiter else "off")],
            ["values", esc(a.source)]])))


def hivoss_steady_state_section(problem, params) -> tuple[str, str]:
    """TC1–TC3 in steady state (:func:`~ribbonopt.simulate.modal_comfort.hivoss_comfort`):
    what a 40 s time run of a lightly damped bridge has not reached yet."""
    rows = []
    a = problem.inertial
    for r in hivoss_comfort(problem, params, TRAFFIC_CLASSES_CHECKED):
        u, c = r["uncontrolled"], r.get("controlled")
        cells = [r["traffic_class"], f"{r['persons']:.1f}", f"{r['load_frequency_hz']:.3f}",
                 f"{u['midspan_acceleration_m_per_s2']:.2f} ({u['verdict']['class']})"]
        if c is None:
            cells += ["–", "–", "–"]
        else:
            cells += [f"{c['midspan_acceleration_m_per_s2']:.2f} ({c['verdict']['class']})",
                      f"{1e3 * max(c['stroke_m']):.0f} of {1e3 * a.stroke_limit_m:.0f}"
                      + (" ✗" if c["stroke_exceeded"] else ""),
                      f"{c['command_N']:.0f} of {a.force_limit_N:.0f}" + (" ✗" if c["force_exceeded"] else "")]
        rows.append(cells)
    return ("HiVoSS traffic classes TC1–TC3 in steady state", (
        "<p>Each class's crowd (HiVoSS: its persons standing on the deck as mass, spread evenly) as the harmonic "
        "load per m² at the loaded bridge's first frequency, signed with mode 1; the steady state of the linear "
        "loop solved in the frequency domain (ribbonopt/simulate/modal_comfort.py), peak midspan acceleration in "
        "m/s² with its comfort class, and the stroke (mm) and command (N) that steady state needs: beyond a "
        "limit (✗) the linear answer does not hold, the time simulation above shows what does. The time runs "
        "of a lightly damped bridge end before their steady state; this is its value.</p>"
        + table(["class", "persons", "load frequency (Hz)", "uncontrolled", "controlled", "stroke needed (mm)",
                 "command needed (N)"], rows)))


def inertial_run_cell(run: dict) -> str:
    """A simulated run's actuator extremes for the report's table."""
    return (f"stroke {1e3 * run['peak_stroke_m']:.1f} of {1e3 * run['stroke_limit_m']:.0f} mm, "
            f"command {run['peak_command_N']:.0f} of {run['force_limit_N']:.0f} N")
