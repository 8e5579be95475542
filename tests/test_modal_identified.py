"""A modal bridge from `identify`'s result with the channels' positions (issue 40, Build 1;
ribbonopt/problem/identified_reader.py, docs/modal-bridge.md).

Shapes at the sensors, frequencies and damping from the record's estimates, the mass
scaling from a stated modal mass or an added-mass test. Checked on a 30 m beam's known
modes (half and full sine, unit modal mass scaled to 15 t): the added-mass formula
recovers the modal mass exactly where the shape at the mass is known, and as the
interpolated shape says where it is read between sensors; the whole path from synthetic
hammer records through `ribbonopt identify` (slow).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from ribbonopt.errors import ProblemError
from ribbonopt.problem.loader import load_problem

L = 30.0
XS = (7.5, 15.0, 22.5)
F_HZ = (2.0, 8.0)
ZETA = (0.012, 0.008)
M_KG = 15000.0


def _shape(k: int, xs=XS) -> list[float]:
    return [math.sin(k * math.pi * x / L) for x in xs]


def _identification(path: Path, freqs, record="beam.csv") -> Path:
    """The layout identify writes (records → analysis → modes with frequency, ζ, shape)."""
    modes = [{"frequency_hz": f, "zeta": z, "shape": _shape(k + 1), "method": "damped_sine_fit"}
             for k, (f, z) in enumerate(zip(freqs, ZETA))]
    modes.append({"frequency_hz": None, "zeta": None, "shape": [], "method": "none"})  # a mode without estimate
    path.write_text(json.dumps({"problem": "x", "records": [
        {"file": record, "channels": ["a1", "a2", "a3"], "analysis": {"modes": modes}}]}))
    return path


def _problem(tmp_path: Path, bridge: str) -> Path:
    p = tmp_path / "beam.toml"
    p.write_text(f'name = "beam"\n[bridge]\nkind = "modal"\nlength_m = {L}\n{bridge}\n'
                 '[actuator]\nkind = "inertial"\n[[actuators]]\nname = "mid"\nposition_m = 15.0\n'
                 '[[sensors]]\nname = "acc"\nposition_m = 15.0\nkind = "acceleration"\n')
    return p


def _loaded_hz(x_m: float, mass_kg: float) -> list[float]:
    """The beam's frequencies with a point mass at x (Rayleigh, shape unchanged)."""
    return [f / math.sqrt(1 + mass_kg * math.sin((k + 1) * math.pi * x_m / L) ** 2 / M_KG) for k, f in enumerate(F_HZ)]


def test_the_record_s_modes_and_shapes_with_a_stated_modal_mass(tmp_path):
    _identification(tmp_path / "id.json", F_HZ)
    pr = load_problem(_problem(tmp_path, 'identification = "id.json"\n'
                                         'channel_positions_m = { a1 = 7.5, a2 = 15.0, a3 = 22.5 }\n'
                                         'modal_mass_kg = [15000, 15000]\n'))
    b = pr.bridge
    assert b.stations_m == (0.0, 7.5, 15.0, 22.5, 30.0)  # the supported ends added
    assert [m.frequency_hz for m in b.modes] == list(F_HZ) and [m.damping_ratio for m in b.modes] == list(ZETA)
    np.testing.assert_allclose(b.modes[0].shape, [0.0, *_shape(1), 0.0], atol=1e-12)  # unit peak already
    assert b.modes[1].shape[1] == pytest.approx(1.0) and b.modes[1].shape[2] == pytest.approx(0.0, abs=1e-12)
    assert [m.modal_mass_kg for m in b.modes] == [M_KG, M_KG]


def test_an_added_mass_test_scales_the_modes(tmp_path):
    """Δm = 750 kg at a sensor (15 m, mode 1's peak; 7.5 m for mode 2): m recovered to the
    rounding of the formula; between sensors (10 m) as the interpolated shape says."""
    from ribbonopt.problem.identified_reader import added_mass_modal_masses

    _identification(tmp_path / "id.json", F_HZ)
    at_sensor = added_mass_modal_masses(F_HZ, _loaded_hz(7.5, 750.0), _shape(1, [7.5]) + _shape(2, [7.5]), 750.0)
    np.testing.assert_allclose(at_sensor, [M_KG, M_KG], rtol=1e-12)

    _identification(tmp_path / "loaded.json", _loaded_hz(10.0, 750.0))
    pr = load_problem(_problem(tmp_path, 'identification = "id.json"\n'
                                         'channel_positions_m = { a1 = 7.5, a2 = 15.0, a3 = 22.5 }\n'
                                         'added_mass = { mass_kg = 750.0, position_m = 10.0, identification = '
                                         '"loaded.json" }\n'))
    st = [0.0, *XS, L]
    for k, m in enumerate(pr.bridge.modes):
        phi_read = float(CubicSpline(st, m.shape)(10.0))  # what the model reads at the mass
        phi_true = math.sin((k + 1) * math.pi * 10.0 / L) / max(abs(v) for v in _shape(k + 1))
        assert m.modal_mass_kg == pytest.approx(M_KG * (phi_read / phi_true) ** 2, rel=1e-9)
    assert pr.bridge.modes[0].modal_mass_kg == pytest.approx(M_KG, rel=0.01)  # mode 1 is read well between sensors
    # a full sine through three sensors is not (docs/modal-bridge.md: 17 % low)
    assert 1 - pr.bridge.modes[1].modal_mass_kg / M_KG == pytest.approx(0.17, abs=0.01)


@pytest.mark.parametrize("bridge, key, words", [
    ('channel_positions_m = { a1 = 7.5, x9 = 15.0 }\nmodal_mass_kg = [1, 1]', "channel_positions_m.x9",
     "no channel 'x9'"),
    ('channel_positions_m = { a1 = 7.5, a2 = 45.0 }\nmodal_mass_kg = [1, 1]', "channel_positions_m.a2",
     "0 to 30 m"),
    ('channel_positions_m = { a1 = 7.5, a2 = 15.0 }', "modal_mass_kg", "has no scale"),
    ('channel_positions_m = { a1 = 7.5, a2 = 15.0 }\nidentified_modes = [3]\nmodal_mass_kg = [1]',
     "identified_modes", "no frequency, damping and shape"),
    ('channel_positions_m = { a1 = 7.5, a2 = 15.0, a3 = 22.5 }\n'
     'added_mass = { mass_kg = 750.0, position_m = 15.0, identification = "loaded.json" }',
     "added_mass.position_m", "hardly moves it"),  # mode 2 has a node at midspan
    ('channel_positions_m = { a1 = 7.5, a2 = 15.0, a3 = 22.5 }\n'
     'added_mass = { mass_kg = 750.0, position_m = 10.0, identification = "id.json" }',
     "added_mass.identification", "did not lower it"),  # the same record twice
])
def test_what_cannot_make_a_modal_bridge_is_refused_naming_the_key(tmp_path, bridge, key, words):
    _identification(tmp_path / "id.json", F_HZ)
    _identification(tmp_path / "loaded.json", _loaded_hz(10.0, 750.0))
    with pytest.raises(ProblemError) as e:
        load_problem(_problem(tmp_path, 'identification = "id.json"\n' + bridge + "\n"))
    assert e.value.key == f"bridge.{key}" and words in str(e.value)


@pytest.mark.slow
def test_from_hammer_records_through_identify_to_a_modal_bridge(tmp_path):
    """Synthetic hammer records of the beam (noise; with and without 750 kg at 10 m), run
    through `ribbonopt identify` (which refuses to pair them with the default bridge but
    writes what it found): the modal bridge they make has the beam's frequencies to 0.01 %,
    its damping to 2 % of the value, its shapes at the sensors to 1e-3 and mode 1's modal
    mass within 1 % (the interpolated shape at 10 m)."""
    from ribbonopt.cli.main import main
    from ribbonopt.labdata.files import write_record
    from ribbonopt.labdata.modal import ModalSystem, hammer_record

    root = Path(__file__).resolve().parents[1]
    shapes = np.column_stack([_shape(k) for k in (1, 2)])
    for name, freqs in (("beam.csv", F_HZ), ("beam_mass.csv", _loaded_hz(10.0, 750.0))):
        system = ModalSystem(np.array(freqs), np.array(ZETA), shapes, np.array([_shape(1, [10.0]) + _shape(2, [10.0])]),
                             ("a1", "a2", "a3"), None)
        h = hammer_record(system, fs=200.0, duration_s=40.0, impacts_s=(1.0, 20.0), force_N=2000.0)
        y = h.data + 1e-4 * np.random.default_rng(0).standard_normal(h.data.shape)
        write_record(tmp_path / name, h.t_s, y, list(h.channels), "csv-comma", unit="m/s^2")
        main(["identify", str(root / "problems" / "tub_setup_a.toml"), "--record", str(tmp_path / name),
              "--results", str(tmp_path / name.replace(".csv", "")), "--no-figures"])
    ident = lambda d: f"{d}/tub_setup_a/identification/identification.json"  # noqa: E731
    pr = load_problem(_problem(tmp_path, f'identification = "{ident("beam")}"\n'
                                         'channel_positions_m = { a1 = 7.5, a2 = 15.0, a3 = 22.5 }\n'
                                         f'added_mass = {{ mass_kg = 750.0, position_m = 10.0, identification = '
                                         f'"{ident("beam_mass")}" }}\n'))
    modes = pr.bridge.modes
    np.testing.assert_allclose([m.frequency_hz for m in modes], F_HZ, rtol=1e-4)
    np.testing.assert_allclose([m.damping_ratio for m in modes], ZETA, rtol=0.02)
    np.testing.assert_allclose(np.abs(modes[0].shape[1:4]), _shape(1), atol=1e-3)
    assert modes[0].modal_mass_kg == pytest.approx(M_KG, rel=0.01)
