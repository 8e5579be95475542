"""A bridge given by its modes and an inertial actuator (issue 40; docs/modal-bridge.md).

Physics checked against independent paths: the plate chain's own CasADi mass matrix, a
half sine's exact values, and the closed-form characteristic polynomial of one mode with
a proof-mass actuator under direct velocity feedback.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla

from ribbonopt.actuator.force_control import equivalent_loop
from ribbonopt.control.loop.continuous import dde_roots
from ribbonopt.control.plant.sampled import continuous_plant
from ribbonopt.errors import ProblemError
from ribbonopt.model.analysis import analyse_model, scenario_moments
from ribbonopt.model.modal_export import modal_problem_text
from ribbonopt.problem.loader import load_problem, parse_problem

ROOT = Path(__file__).resolve().parents[1]
P = np.polynomial.polynomial


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    """The default bridge and the same bridge written as its own seven modes, its people
    adding mass only (no weight stiffening)."""
    chain = load_problem(ROOT / "problems" / "tub_setup_a.toml")
    path = tmp_path_factory.mktemp("modal") / "tub_modal.toml"
    path.write_text(modal_problem_text(chain, stiffening=False))
    return chain, load_problem(path)


def test_the_default_bridge_as_its_own_modes_has_its_modes(pair):
    chain, modal = pair
    a, b = analyse_model(chain), analyse_model(modal)
    np.testing.assert_allclose(b.modes.frequencies_hz, a.modes.frequencies_hz, rtol=1e-9)
    np.testing.assert_allclose(b.modes.modal_masses_kg, a.modes.modal_masses_kg, rtol=1e-9)
    np.testing.assert_allclose(b.damping_ratios, a.damping_ratios, rtol=1e-9)
    assert b.modes.types == a.modes.types
    xs = np.linspace(0, chain.bridge.length_m, 97)  # the shapes along the deck, not only at the joints
    np.testing.assert_allclose(b.chain.layout.interpolation_matrix(xs) @ b.modes.shapes,
                               a.chain.layout.interpolation_matrix(xs) @ a.modes.shapes, atol=1e-9)


def test_pedestrians_add_the_mass_the_chain_gives_them(pair):
    """The design scenarios' loaded frequencies against the chain's own mass matrix with the
    same people, at the empty deck's stiffness. What the modal bridge leaves out is the
    people's horizontal motion on the sagged chain: ~(4 s/L)² = 2.7e-3 of their vertical
    kinetic energy (sag s = 0.17 m on 13.04 m), times their share of the modal mass (≤ 0.35
    at 15 people), half of it in frequency: ≤ 0.05 %."""
    chain, modal = pair
    empty = analyse_model(chain)
    worst = 0.0
    for sc in chain.scenarios:
        M = np.asarray(empty.chain.mass_matrix(empty.op.q, empty.p, scenario_moments(chain, empty.chain, sc)))
        f_chain = np.sqrt(sla.eigh(empty.linear.K, 0.5 * (M + M.T), eigvals_only=True)) / (2 * np.pi)
        f_modal = analyse_model(modal, sc.name).modes.frequencies_hz
        worst = max(worst, float(np.max(np.abs(f_modal / f_chain - 1))))
    assert worst < 5e-4


def test_with_its_weight_stiffening_the_modal_default_bridge_has_the_chain_s_loaded_frequencies():
    """The issue's test: every mode of the design scenarios within 0.5 % of the plate
    chain's, the shipped modal problem carrying the chain's stiffening per kg at its joints."""
    chain = load_problem(ROOT / "problems" / "tub_setup_a.toml")
    modal = load_problem(ROOT / "problems" / "tub_setup_a_modal.toml")
    assert modal.bridge.weight_stiffening_N_per_m_per_kg is not None
    for sc in chain.scenarios:
        f_chain = analyse_model(chain, sc.name).modes.frequencies_hz
        f_modal = analyse_model(modal, sc.name).modes.frequencies_hz
        assert np.max(np.abs(f_modal / f_chain - 1)) < 0.002, sc.name  # docs/modal-bridge.md: within 0.2 %


def test_a_crowd_stiffens_the_ribbon_which_mass_alone_misses(pair):
    """The stress ribbon's weight raises its horizontal force: the chain's loaded mode 1
    is above the mass-only modal bridge's (docs/modal-bridge.md states the gap)."""
    chain, modal = pair
    gap = {}
    for name in ("one_pedestrian_midspan", "tc1_15_spread"):
        f_chain = analyse_model(chain, name).modes.frequencies_hz[0]
        gap[name] = 100 * (1 - analyse_model(modal, name).modes.frequencies_hz[0] / f_chain)
    assert gap["one_pedestrian_midspan"] == pytest.approx(0.56, abs=0.005)  # the figures docs/modal-bridge.md gives
    assert gap["tc1_15_spread"] == pytest.approx(5.1, abs=0.05)


def test_the_generic_footbridge_s_stroke_limited_force():
    """docs/modal-bridge.md: at 2.0 Hz the default actuator's 75 mm stroke allows 281 N of
    its 445 N, the deck held still; the joint tuner's stand-in holds the stroke limiter's
    start (70 %, 197 N), the full stroke with the limiter off; the single loop, which holds
    the stroke itself, the coil's 445 N."""
    import dataclasses

    from ribbonopt.control.tuner.floors import available_force_N

    pr = load_problem(ROOT / "problems" / "generic_steel_footbridge.toml")
    assert analyse_model(pr).modes.frequencies_hz[0] == pytest.approx(2.0, rel=1e-9)
    assert available_force_N(pr, 0) == pytest.approx(0.7 * 281.0, abs=0.5)
    off = dataclasses.replace(pr, inertial=dataclasses.replace(pr.inertial, stroke_limiter=False))
    assert available_force_N(off, 0) == pytest.approx(281.0, abs=0.5)
    assert available_force_N(pr, 0, stroke_constrained=True) == 445.0


def test_fewer_retained_modes_bound_the_loaded_frequencies_from_above(pair, tmp_path):
    """Rayleigh–Ritz: three retained modes give loaded frequencies at or above all seven's."""
    chain, full = pair
    path = tmp_path / "three.toml"
    path.write_text(modal_problem_text(chain, n_modes=3, stiffening=False))
    three = load_problem(path)
    for sc in chain.scenarios:
        f3 = analyse_model(three, sc.name).modes.frequencies_hz
        f7 = analyse_model(full, sc.name).modes.frequencies_hz[:3]
        assert np.all(f3 >= f7 * (1 - 1e-12))
        assert np.all(f3 <= f7 * 1.01)  # and close: the people couple the low modes little to the high


def _beam(interpolation="cubic_spline", n_stations=9, L=30.0, **extra):
    x = np.linspace(0, L, n_stations)
    b = {"kind": "modal", "length_m": L, "stations_m": list(x), "interpolation": interpolation,
         "modes": [{"frequency_hz": 2.0, "damping_percent": 0.5, "modal_mass_kg": 15000.0,
                    "shape": list(np.sin(np.pi * x / L))}]}
    b.update(extra)
    return b


def test_the_documented_interpolation_errors_of_a_half_sine():
    """docs/modal-bridge.md: 9 stations of a half sine, spline within 3e-4, linear 1.9e-2 off
    (the chord below the arc in the bays beside the peak: sin(7π/16) − (sin(3π/8) + 1)/2)."""
    xs = np.linspace(0, 30.0, 601)
    exact = np.sin(np.pi * xs / 30.0)
    err = {}
    for kind in ("cubic_spline", "linear"):
        res = analyse_model(parse_problem({"bridge": _beam(kind)}))
        err[kind] = np.max(np.abs(res.chain.layout.interpolation_matrix(xs)[:, 0] - exact))
    assert err["cubic_spline"] < 3e-4
    chord = np.sin(7 * np.pi / 16) - (np.sin(3 * np.pi / 8) + 1) / 2
    assert err["linear"] == pytest.approx(chord, rel=1e-3)


def test_one_pedestrian_on_a_one_mode_beam_is_the_rayleigh_quotient():
    res = analyse_model(parse_problem({"bridge": _beam(), "scenarios": [
        {"name": "one", "masses_kg": [80.0], "positions_m": [10.0]}]}), "one")
    phi = np.sin(np.pi * 10.0 / 30.0)
    expected = 2.0 / np.sqrt(1 + 80.0 * phi**2 / 15000.0)
    np.testing.assert_allclose(res.modes.frequencies_hz[0], expected, rtol=1e-4)  # spline ≈ sine at x = 10 m


def test_a_csv_of_stations_by_modes_gives_the_table_s_bridge(tmp_path):
    x = np.linspace(0, 30.0, 7)
    s1, s2 = np.sin(np.pi * x / 30), np.sin(2 * np.pi * x / 30)
    rows = ["position (m); mode 1; mode 2  # exported by an FE program"]
    rows += [f"{a:.6f}; {b:.9f}; {c:.9f}".replace(".", ",") for a, b, c in zip(x, s1, s2)]
    (tmp_path / "shapes.csv").write_text("\n".join(rows) + "\n\n")
    modes = [{"frequency_hz": 2.0, "damping_percent": 0.5, "modal_mass_kg": 15000.0},
             {"frequency_hz": 7.9, "damping_percent": 0.6, "modal_mass_kg": 15000.0}]
    from_csv = parse_problem({"bridge": {"kind": "modal", "length_m": 30.0, "shapes_csv": "shapes.csv",
                                         "modes": modes}}, file=str(tmp_path / "p.toml"))
    table = parse_problem({"bridge": {"kind": "modal", "length_m": 30.0, "stations_m": list(x),
                                      "modes": [dict(m, shape=list(s)) for m, s in zip(modes, (s1, s2))]}})
    a, b = analyse_model(from_csv), analyse_model(table)
    np.testing.assert_allclose(a.modes.frequencies_hz, b.modes.frequencies_hz, rtol=1e-12)
    np.testing.assert_allclose(a.chain.layout.shapes, b.chain.layout.shapes, atol=1e-8)
    assert a.modes.types == ("symmetric", "antisymmetric")


@pytest.mark.parametrize("bridge, key, words", [
    (_beam(stations_m=[1.0, 15.0, 30.0]), "bridge.stations_m", "from 0 to length_m"),
    (_beam(stations_m=[0.0, 20.0, 10.0, 30.0]), "bridge.stations_m", "increasing"),
    ({**_beam(), "modes": [{"frequency_hz": 2.0, "damping_percent": 0.5, "modal_mass_kg": 1.0,
                             "shape": [0, 1, 0]}]}, "bridge.modes[0].shape", "expected 9 values"),
    ({**_beam(), "modes": []}, "bridge.modes", "at least one"),
    ({**_beam(), "interpolation": "quintic"}, "bridge.interpolation", "cubic_spline"),
    ({**_beam(), "kind": "truss"}, "bridge.kind", "plate_chain"),
])
def test_a_bad_modal_bridge_is_refused_naming_the_key(bridge, key, words):
    with pytest.raises(ProblemError) as exc:
        parse_problem({"bridge": bridge}, file="bad.toml")
    assert exc.value.key == key and words in str(exc.value) and "bad.toml" in str(exc.value)


def test_a_weight_stiffening_of_the_wrong_shape_is_refused():
    with pytest.raises(ProblemError, match="one 1 × 1 matrix of finite numbers per station") as exc:
        parse_problem({"bridge": {**_beam(), "weight_stiffening_N_per_m_per_kg": [[[1.0]]] * 8}})
    assert exc.value.key == "bridge.weight_stiffening_N_per_m_per_kg"


def test_a_ragged_csv_is_refused_naming_the_line(tmp_path):
    (tmp_path / "s.csv").write_text("0,0\n15,1\n30\n")
    with pytest.raises(ProblemError, match="line 3: 1 columns"):
        parse_problem({"bridge": {"kind": "modal", "length_m": 30.0, "shapes_csv": "s.csv",
                                  "modes": [{"frequency_hz": 2.0, "damping_percent": 0.5, "modal_mass_kg": 1e4}]}},
                      file=str(tmp_path / "p.toml"))


def test_actuator_kinds_belong_to_their_bridges():
    with pytest.raises(ProblemError, match="point forces on a modal bridge") as exc:
        parse_problem({"bridge": load_problem(ROOT / "problems" / "tub_setup_a.toml").raw["bridge"],
                       "actuator": {"kind": "inertial"}}, file="x.toml")
    assert exc.value.key == "actuator.kind"
    with pytest.raises(ProblemError, match="pretension_N belong to muscle pairs"):
        parse_problem({"bridge": _beam(), "actuators": [{"name": "a", "position_m": 15.0, "pretension_N": 600.0}]})


# --- one mode, one inertial actuator, direct velocity feedback --------------------------------

def _one_mode_dvf(latency_s=0.0):
    pr = parse_problem({"bridge": _beam(), "actuator": {"kind": "inertial", "latency_s": latency_s},
                        "actuators": [{"name": "mid", "position_m": 15.0}],
                        "sensors": [{"name": "v", "position_m": 15.0, "kind": "velocity"}]})
    loop = equivalent_loop(pr).equivalent
    return pr, loop, continuous_plant(analyse_model(pr), loop)


def _characteristic(pr, loop, g):
    """D0(s)(1 + τ s) and g m s³: bridge mode (M1, C1, K1) and proof mass (m, c, k) on the
    deck, coil force f = −g v G(s) with G = e^{−sθ}/(1 + τ s). Eliminating the mass gives
    (M1 s² + (C1+c) s + K1+k + g s G)(m s² + c s + k) − (c s + k)(c s + k + g s G) = 0, whose
    g terms are g s G m s²: so D0 (1 + τ s) + g m s³ e^{−sθ} = 0 with D0 the passive pair's."""
    a = pr.inertial
    M1, w1 = 15000.0, 2 * np.pi * 2.0
    K1, C1 = M1 * w1**2, 2 * 0.005 * M1 * w1
    m, k, c = a.moving_mass_kg, a.suspension_stiffness_N_per_m, a.suspension_damping_Ns_per_m
    D0 = P.polysub(P.polymul([K1 + k, C1 + c, M1], [k, c, m]), P.polymul([k, c], [k, c]))
    return P.polymul(D0, [1.0, loop.b_s]), np.array([0.0, 0.0, 0.0, g * m])


@pytest.mark.parametrize("gain", [0.0, 800.0, 3000.0, 20000.0])
def test_direct_velocity_feedback_poles_are_the_two_dof_polynomial_s_roots(gain):
    pr, loop, cont = _one_mode_dvf()
    assert cont.delay_s == 0.0
    lead, fb = _characteristic(pr, loop, gain)
    expected = np.sort_complex(P.polyroots(P.polyadd(lead, fb)))
    got = np.sort_complex(np.linalg.eigvals(cont.A - gain * cont.B @ cont.C))
    np.testing.assert_allclose(got, expected, rtol=1e-6)


@pytest.mark.parametrize("gain", [800.0, 3000.0])
def test_direct_velocity_feedback_poles_with_the_exact_delay(gain):
    """θ = 20 ms: the state-space DDE x' = A x − g B C x(t − θ), its roots by spectral
    collocation refined by Newton on det(sI − A + g B C e^{−sθ}), are roots of the analytic
    quasi-polynomial D0(s)(1 + τ s) + g m s³ e^{−sθ} to 1e-6."""
    theta = 0.02
    pr, loop, cont = _one_mode_dvf(theta)
    assert cont.delay_s == theta
    lead, fb = _characteristic(pr, loop, gain)
    A, A1 = cont.A, -gain * cont.B @ cont.C
    I = np.eye(A.shape[0])

    def chi(s):
        return P.polyval(s, lead) + np.exp(-s * theta) * P.polyval(s, fb)

    roots = dde_roots(A, A1, theta, 40)
    low = roots[(np.abs(roots) < 2 * np.pi * 5) & (roots.imag > 0)]  # the structure's and the mass's modes
    assert len(low) >= 2
    for s in low:
        for _ in range(30):  # Newton on the state-space determinant, independent of chi
            T = s * I - A - A1 * np.exp(-s * theta)
            dT = I + theta * A1 * np.exp(-s * theta)
            step = 1.0 / np.trace(np.linalg.solve(T, dT))
            s = s - step
            if abs(step) < 1e-13 * abs(s):
                break
        scale = abs(P.polyval(s, lead)) + abs(P.polyval(s, fb))
        assert abs(chi(s)) < 1e-9 * scale
        s2 = s
        for _ in range(5):  # and Newton on chi from there does not move it
            h = 1e-7 * abs(s2)
            s2 = s2 - chi(s2) / ((chi(s2 + h) - chi(s2 - h)) / (2 * h))
        assert abs(s2 - s) < 1e-6 * abs(s)
    # the delay matters: mode 1's root moved from the undelayed one by 100× the tolerance or more
    undelayed = P.polyroots(P.polyadd(lead, fb))
    s1 = min(low, key=lambda r: abs(abs(r) - 2 * np.pi * 2.0))
    assert np.min(np.abs(undelayed - s1)) > 1e-4 * abs(s1)


def test_the_available_force_is_the_coil_or_the_stroke_limit():
    from ribbonopt.actuator.inertial import InertialActuatorSpec, available_force_N, stroke_limited_force_N

    a = InertialActuatorSpec()
    w = 2 * np.pi * 2.0
    # far above the suspension the mass is nearly free: F ≈ m ω² s_max
    assert stroke_limited_force_N(a, 2 * np.pi * 50) == pytest.approx(
        a.moving_mass_kg * (2 * np.pi * 50) ** 2 * a.stroke_limit_m, rel=0.01)
    assert available_force_N(a, w) == min(a.force_limit_N, stroke_limited_force_N(a, w))
    assert available_force_N(a, 2 * np.pi * a.suspension_frequency_hz) < a.force_limit_N  # resonance: stroke rules


def test_tuning_a_modal_footbridge_with_an_inertial_actuator():
    """The single-loop tuner on the generic footbridge (a few scenarios): the design damps
    mode 1 well above its open loop within the coil's force and the proof mass's stroke
    at the design response (tests/test_modal_stroke.py checks that constraint), and the discrete
    design's ζ₁ is the continuous loop's with the exact delay (an independent path: the
    delay equation's roots with the continuous filter) to 0.05 pp."""
    import tomllib

    from ribbonopt.control.checks.continuous import continuous_mode1
    from ribbonopt.control.tuner.tuning import tune

    raw = tomllib.loads((ROOT / "problems" / "generic_steel_footbridge.toml").read_text())
    raw["tuning"] = {"random_scenarios": 2, "adversarial_rounds": 1, "adversarial_samples": 4,
                     "heldout_scenarios": 0, "variant": "velocity", "seed": 3}
    pr = parse_problem(raw, file="generic.toml")
    res = tune(pr, equivalent_loop(pr).equivalent, certify=False)
    assert res.open_loop_zeta1 == pytest.approx(0.004, rel=1e-6)
    assert res.worst_case_zeta1 > res.open_loop_zeta1 + 0.005
    assert res.force_amplitude_N <= res.force_available_N * (1 + 1e-6)
    assert res.force_available_N == 445.0 and res.stroke_ratio <= 1 + 1e-6
    cc = continuous_mode1(res.plants.sampled[0].cont, res.params)
    assert cc["zeta1_continuous"] == pytest.approx(res.nominal_zeta1, abs=5e-4)
    assert cc["rightmost_real_part"] < 0  # the proof mass's own mode stays stable too


# --- simulation with the actuator's limits ------------------------------------------------------

def _generic_design():
    from ribbonopt.control.loop.structure import ControllerParams

    # a design of the tuner for the generic footbridge (test above; velocity feedback)
    return ControllerParams(gains_Ns_per_m=(3450.0,), delay_s=0.2979, highpass_hz=0.2, lowpass_hz=30.0,
                            variant="velocity", signs=(-1.0,), sample_time_s=0.001)


def test_a_simulated_free_decay_has_the_tuner_s_closed_loop_damping():
    """The time simulation (RK4, its own equations of the proof mass) and the tuner's exact
    discrete closed loop (tracked eigenvalue) are independent paths to mode 1's damping."""
    from scipy.signal import find_peaks

    from ribbonopt.control.loop.closed_loop import track_modes
    from ribbonopt.control.plant.sampled import sample_plant
    from ribbonopt.simulate.modal import simulate_modal

    pr = load_problem(ROOT / "problems" / "generic_steel_footbridge.toml")
    params = _generic_design()
    zeta_eig = track_modes(sample_plant(_cont(pr), params.sample_time_s), params).zeta[0]
    run = simulate_modal(pr, params, 8.0, eta0_m=[1e-3, 0, 0])
    e, t = run.modal_m[:, 0], run.t_s
    pk, _ = find_peaks(e)
    pk = pk[t[pk] > 3.0]  # the proof mass's own transient (ζ 25 %) gone
    slope = np.polyfit(t[pk], np.log(e[pk]), 1)[0]
    f_d = 1 / np.mean(np.diff(t[pk]))
    zeta_sim = -slope / (2 * np.pi * f_d)
    assert zeta_eig > 0.012  # a design that damps
    assert zeta_sim == pytest.approx(zeta_eig, abs=2e-4)
    assert not run.summary()["stroke_exceeded"] and run.stroke_saturated_s == 0.0


def _cont(pr):
    return continuous_plant(analyse_model(pr), equivalent_loop(pr).equivalent)


def test_a_load_beyond_the_stroke_is_reported_with_its_peak_and_time():
    """A resonant point load at midspan: 200 N stays within the 75 mm stroke; 2 kN drives
    the command past the coil's 445 N and the mass into its end stops. Without the stroke
    limiter (tests/test_stroke_limiter.py): this is the report of a run beyond the stroke."""
    import dataclasses

    from ribbonopt.simulate.modal import simulate_modal

    shipped = load_problem(ROOT / "problems" / "generic_steel_footbridge.toml")
    pr = dataclasses.replace(shipped, inertial=dataclasses.replace(shipped.inertial, stroke_limiter=False))
    params = _generic_design()
    f1 = 2.0

    def load(amplitude_N):
        return lambda t: amplitude_N * np.sin(2 * np.pi * f1 * t)

    small = simulate_modal(pr, params, 5.0, force_N=load(200.0)).summary()
    assert not small["stroke_exceeded"] and small["stroke_saturated_s"] == 0.0
    assert not small["force_saturated"] and small["peak_stroke_m"] < 0.075
    big = simulate_modal(pr, params, 5.0, force_N=load(2000.0))
    s = big.summary()
    assert s["stroke_exceeded"] and s["peak_stroke_m"] > 0.075
    assert 0.0 < s["stroke_saturated_s"] < 5.0
    assert s["force_saturated"] and s["peak_command_N"] > 445.0 and s["force_saturated_s"] > 0.0
    assert np.max(np.abs(big.coil_force_N)) <= 445.0 * (1 + 1e-9)  # the clip acts before the coil
    held = simulate_modal(shipped, params, 5.0, force_N=load(2000.0)).summary()  # the limiter keeps it inside
    assert held["peak_stroke_m"] < 0.075 and held["stroke_saturated_s"] == 0.0 and held["stroke_limited_s"] > 0


# --- a universal file (UFF 55 with 2411 nodes) -------------------------------------------------

def _uff_text(L=30.0, n=7, masses=(15000.0, 0.0), zetas=(0.005, 0.006), freqs=(2.0, 7.9)):
    """Nodes on both edges of the deck (y = ±1.25 m) at n positions from x = 100 m; mode 2 a
    bending shape with an edge-to-edge twist that averaging must cancel; fields that touch."""
    x = np.linspace(0, L, n)
    lines = ["    -1", "  2411"]
    label = {}
    for i, xi in enumerate(x):
        for side, y in enumerate((-1.25, 1.25)):
            nid = 1001 + 2 * i + side
            label[nid] = (xi, y)
            lines += [f"{nid:10d}{1:10d}{1:10d}{11:10d}", f"{100 + xi:25.16E}{y:25.16E}{0.0:25.16E}"]
    lines.append("    -1")
    for k, (f, m, z) in enumerate(zip(freqs, masses, zetas), 1):
        lines += ["    -1", "    55", "mode shapes", "FE model", "NONE", "NONE", "NONE",
                  f"{1:10d}{2:10d}{2:10d}{8:10d}{2:10d}{3:10d}", f"{2:10d}{4:10d}{1:10d}{k:10d}",
                  f"{f:13.5E}{m:13.5E}{z:13.5E}{0.0:13.5E}"]
        for nid, (xi, y) in label.items():
            w = np.sin(k * np.pi * xi / L) + (0.3 * y * np.sin(np.pi * xi / L) if k == 2 else 0.0)
            lines += [f"{nid:10d}", f"{1e-3 * xi:.5E}{-0.02:.5E}{w:13.5E}"]  # x, y, z touching; z is vertical
        lines.append("    -1")
    return "\n".join(lines) + "\n"


def test_a_universal_file_s_modes_are_the_table_s(tmp_path):
    (tmp_path / "modes.unv").write_text(_uff_text())
    uff = parse_problem({"bridge": {"kind": "modal", "length_m": 30.0, "uff_file": "modes.unv", "uff_origin_m": 100.0}},
                        file=str(tmp_path / "p.toml"))
    x = np.linspace(0, 30.0, 7)
    table = parse_problem({"bridge": {"kind": "modal", "length_m": 30.0, "stations_m": list(x), "modes": [
        {"frequency_hz": 2.0, "damping_percent": 0.5, "modal_mass_kg": 15000.0, "shape": list(np.sin(np.pi * x / 30))},
        {"frequency_hz": 7.9, "damping_percent": 0.6, "modal_mass_kg": 1.0,  # 0 in the file: unit modal mass
         "shape": list(np.sin(2 * np.pi * x / 30))}]}})
    a, b = analyse_model(uff), analyse_model(table)
    np.testing.assert_allclose(a.modes.frequencies_hz, b.modes.frequencies_hz, rtol=1e-12)
    np.testing.assert_allclose(a.modes.modal_masses_kg, b.modes.modal_masses_kg, rtol=1e-5)  # 6 digits in the file
    np.testing.assert_allclose(a.damping_ratios, [0.005, 0.006], rtol=1e-9)
    np.testing.assert_allclose(a.chain.layout.shapes, b.chain.layout.shapes, atol=1e-5)  # the twist averaged out


def test_a_universal_file_without_what_is_needed_is_refused(tmp_path):
    text = _uff_text()
    (tmp_path / "nodes_missing.unv").write_text(text[text.index("    -1\n    55"):])
    with pytest.raises(ProblemError, match="no node coordinates"):
        parse_problem({"bridge": {"kind": "modal", "length_m": 30.0, "uff_file": "nodes_missing.unv"}},
                      file=str(tmp_path / "p.toml"))
    (tmp_path / "m.unv").write_text(text)
    with pytest.raises(ProblemError, match="must run from 0 to length_m"):  # the origin left at 0: x from 100 m
        parse_problem({"bridge": {"kind": "modal", "length_m": 30.0, "uff_file": "m.unv"}},
                      file=str(tmp_path / "p.toml"))
    with pytest.raises(ProblemError, match="mode 5 is not in the file"):
        parse_problem({"bridge": {"kind": "modal", "length_m": 30.0, "uff_file": "m.unv", "uff_origin_m": 100.0,
                                  "uff_modes": [1, 5]}}, file=str(tmp_path / "p.toml"))
    (tmp_path / "z.unv").write_text(_uff_text(zetas=(0.0, 0.0)))
    with pytest.raises(ProblemError, match="gives no damping"):
        parse_problem({"bridge": {"kind": "modal", "length_m": 30.0, "uff_file": "z.unv", "uff_origin_m": 100.0}},
                      file=str(tmp_path / "p.toml"))


@pytest.mark.parametrize("argv", [["actuator", "response", "P"]])  # identify and study: test_modal_identify.py
def test_stages_written_for_the_plate_chain_refuse_a_modal_bridge_with_exit_2(argv, tmp_path, capsys):
    from ribbonopt.cli.main import main

    (tmp_path / "r.csv").write_text("t,a\n0,0\n0.001,0\n")
    where = {"P": str(ROOT / "problems" / "generic_steel_footbridge.toml"), "r.csv": str(tmp_path / "r.csv")}
    rc = main([where.get(x, x) for x in argv] + ["--results", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2 and "[bridge.kind]" in err and "modal" in err and "Traceback" not in err
    assert not any(tmp_path.rglob("*.json"))  # nothing half-written


# --- the HiVoSS comfort question in steady state ----------------------------------------------

def test_the_steady_state_of_one_mode_with_a_passive_proof_mass_is_the_two_dof_receptance():
    from ribbonopt.simulate.modal_comfort import crowd_steady_state
    from ribbonopt.problem.schema import PedestrianScenario

    pr, _, _ = _one_mode_dvf()
    a = pr.inertial
    M1, w1 = 15000.0, 2 * np.pi * 2.0
    K1, C1 = M1 * w1**2, 2 * 0.005 * M1 * w1
    m, k, c = a.moving_mass_kg, a.suspension_stiffness_N_per_m, a.suspension_damping_Ns_per_m
    for f in (1.7, 2.0, 2.3):
        w = 2 * np.pi * f
        ks = k + 1j * c * w
        det = (K1 + ks - M1 * w**2 + 1j * C1 * w) * (ks - m * w**2) - ks**2
        X = 100.0 * (ks - m * w**2) / det  # 100 N at the antinode (shape 1 there)
        Z = ks * X / (ks - m * w**2)
        ss = crowd_steady_state(pr, None, PedestrianScenario("empty"), np.array([100.0]), f)
        assert ss["midspan_acceleration_m_per_s2"] == pytest.approx(w**2 * abs(X), rel=1e-9)
        assert ss["stroke_m"][0] == pytest.approx(abs(Z - X), rel=1e-9)


def test_the_generic_footbridge_answers_the_hivoss_comfort_question():
    """TC1–TC3 without and with the design: the crowd (HiVoSS: 15 persons for TC1 and, on
    75 m² at 0.2 P/m², TC2; 0.5 P/m² for TC3), the comfort classes, and the stroke the
    controlled steady state would need (docs/modal-bridge.md quotes these)."""
    from ribbonopt.simulate.modal_comfort import hivoss_comfort

    pr = load_problem(ROOT / "problems" / "generic_steel_footbridge.toml")
    rows = {r["traffic_class"]: r for r in hivoss_comfort(pr, _generic_design())}
    assert [rows[t]["persons"] for t in ("TC1", "TC2", "TC3")] == [15.0, 15.0, 37.5]
    for r in rows.values():
        assert r["controlled"]["midspan_acceleration_m_per_s2"] < 0.5 * r["uncontrolled"]["midspan_acceleration_m_per_s2"]
        assert r["uncontrolled"]["verdict"]["class"] == "CL4"
    assert rows["TC1"]["uncontrolled"]["midspan_acceleration_m_per_s2"] == pytest.approx(3.44, abs=0.01)
    assert rows["TC1"]["controlled"]["midspan_acceleration_m_per_s2"] == pytest.approx(0.96, abs=0.01)
    assert rows["TC1"]["controlled"]["verdict"]["class"] == "CL2"
    assert rows["TC3"]["controlled"]["verdict"]["class"] == "CL3"
    assert rows["TC1"]["controlled"]["stroke_exceeded"] and rows["TC3"]["controlled"]["stroke_exceeded"]
    assert rows["TC1"]["controlled"]["stroke_m"][0] == pytest.approx(0.078, abs=0.001)


@pytest.mark.slow
def test_the_steady_state_is_what_the_time_simulation_settles_to():
    """TC1's crowd on the generic footbridge, controlled, the stroke limit lifted: the time
    run's last cycles have the frequency-domain amplitude within 1 % (the steady state
    needs ~5 time constants of ζ₁ = 1.65 %: 25 s)."""
    from ribbonopt.problem.schema import PedestrianScenario
    from ribbonopt.simulate.modal import simulate_modal
    from ribbonopt.simulate.modal_comfort import crowd_load_vector, crowd_steady_state, hivoss_comfort

    pr = load_problem(ROOT / "problems" / "generic_steel_footbridge.toml")
    pr = dataclasses.replace(pr, inertial=dataclasses.replace(pr.inertial, stroke_limit_m=1.0, force_limit_N=1e4))
    tc1 = hivoss_comfort(pr, _generic_design(), ("TC1",))[0]
    crowd = PedestrianScenario("c", (75.0,) * 15, tuple((np.arange(15) + 0.5) * 2.0))
    f, amp = tc1["load_frequency_hz"], tc1["load_amplitude_N_per_m2"]
    ss = crowd_steady_state(pr, _generic_design(), crowd, amp * crowd_load_vector(pr), f)
    run = simulate_modal(pr, _generic_design(), 25.0, force_N=lambda t: amp * np.cos(2 * np.pi * f * t),
                         load_vector=crowd_load_vector(pr), scenario=crowd)
    tail = run.midspan_acceleration_m_per_s2[run.t_s > 23.0]
    assert np.max(np.abs(tail)) == pytest.approx(ss["midspan_acceleration_m_per_s2"], rel=0.01)
    assert np.max(np.abs(run.stroke_m[run.t_s > 23.0])) == pytest.approx(ss["stroke_m"][0], rel=0.01)


def test_the_shipped_modal_default_bridge_is_what_modal_export_writes():
    chain = load_problem(ROOT / "problems" / "tub_setup_a.toml")
    assert (ROOT / "problems" / "tub_setup_a_modal.toml").read_text() == modal_problem_text(chain), \
        "regenerate: python -m ribbonopt.model.modal_export problems/tub_setup_a.toml problems/tub_setup_a_modal.toml"


def test_the_same_muscle_pairs_on_the_default_bridge_s_modes_give_the_chain_s_plant():
    """Muscle pairs on the modal bridge by their modal forces (modal_export): the tuner's
    continuous plant, command to the midspan accelerometer with the force loop, is the
    plate chain's at the empty deck (to 1e-6 over 0.5-12 Hz). With a crowd the two part
    by the ribbon's weight stiffening, which the modal bridge leaves out."""
    chain = load_problem(ROOT / "problems" / "tub_setup_a.toml")
    modal = parse_problem(__import__("tomllib").loads(modal_problem_text(chain, actuator="muscle_pair")),
                          file="m.toml")
    assert modal.inertial is None and modal.bridge.kind == "modal"
    loop = equivalent_loop(chain).equivalent

    def response(pr, f):
        c = continuous_plant(analyse_model(pr), loop)
        s = 2j * np.pi * f
        return (c.C[0] @ np.linalg.solve(s * np.eye(c.A.shape[0]) - c.A, c.B[:, 0])) + c.D[0, 0]

    for f in (0.5, 1.33, 2.48, 3.85, 7.0, 12.0):
        assert response(modal, f) == pytest.approx(response(chain, f), rel=1e-6)


def test_a_muscle_pair_on_a_modal_bridge_needs_its_modal_forces():
    with pytest.raises(ProblemError, match="needs modal_forces_N_per_N") as exc:
        parse_problem({"bridge": _beam(), "actuator": {"kind": "muscle_pair"},
                       "actuators": [{"name": "a", "position_m": 15.0, "pretension_N": 600.0}]})
    assert exc.value.key == "actuators[0].modal_forces_N_per_N"
    with pytest.raises(ProblemError, match="1 modes; give one per mode"):
        parse_problem({"bridge": _beam(), "actuator": {"kind": "muscle_pair"},
                       "actuators": [{"name": "a", "position_m": 15.0, "pretension_N": 600.0,
                                      "modal_forces_N_per_N": [0.5, 0.1]}]})


@pytest.mark.slow
def test_the_tuned_worst_case_damping_of_the_modal_default_bridge_is_the_chain_s():
    """The issue's test: the default bridge as its own modes, the same muscle pairs (by their
    modal forces), tuned with the default [tuning]: worst-case ζ₁ within 0.2 pp of the
    plate chain's design (measured 4.742 % against 4.760 %, docs/modal-bridge.md)."""
    import tomllib

    from ribbonopt.control.tuner.tuning import tune

    chain = load_problem(ROOT / "problems" / "tub_setup_a.toml")
    modal = parse_problem(tomllib.loads(modal_problem_text(chain, actuator="muscle_pair")), file="m.toml")
    loop = equivalent_loop(chain).equivalent
    a = tune(chain, loop, certify=False, compare_nominal=False)
    b = tune(modal, loop, certify=False, compare_nominal=False)
    assert abs(b.worst_case_zeta1 - a.worst_case_zeta1) < 0.002


def test_a_spreadsheet_s_csv_with_a_byte_order_mark_and_tabs_keeps_its_first_station(tmp_path):
    x = np.linspace(0, 30.0, 5)
    body = "\n".join(f"{a:g}\t{np.sin(np.pi * a / 30):.9f}".replace(".", ",") for a in x)
    (tmp_path / "s.csv").write_text("\ufeff" + body + "\n# end of export\n", encoding="utf-8")
    pr = parse_problem({"bridge": {"kind": "modal", "length_m": 30.0, "shapes_csv": "s.csv",
                                   "modes": [{"frequency_hz": 2.0, "damping_percent": 0.5, "modal_mass_kg": 1e4}]}},
                       file=str(tmp_path / "p.toml"))
    assert pr.bridge.stations_m == tuple(x)
