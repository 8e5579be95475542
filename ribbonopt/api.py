"""The Python API: the whole chain without the command line.

>>> import ribbonopt as ro
>>> problem = ro.load_problem("problems/tub_setup_a.toml")       # doctest: +SKIP
>>> model = ro.analyse(problem)                                    # doctest: +SKIP
>>> design = ro.tune(problem)                                      # doctest: +SKIP
>>> controller = ro.tuned_controller(problem, design)              # doctest: +SKIP
>>> walk = ro.simulate(problem, controller, "walk", duration_s=20) # doctest: +SKIP
>>> package = ro.export(problem, controller)                       # doctest: +SKIP

Every function takes a loaded :class:`~ribbonopt.problem.schema.Problem` and returns a
typed, frozen result; none of them writes a file unless asked to (``export(out=…)``),
and none prints. The stage functions of :mod:`ribbonopt.stages` write the files the CLI
writes.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["load_problem", "analyse", "identify", "tune", "tuned_controller", "read_tuning", "simulate", "export",
           "control_loops", "write_mat"]


def load_problem(path: str | Path):
    """Read and validate a problem file.

    Parameters
    ----------
    path : str or Path
        A TOML problem file (docs/problem-format.md).

    Returns
    -------
    Problem
        Frozen, validated; ``problem.raw`` is the parsed TOML.

    Raises
    ------
    ProblemError
        Naming the file, the key, the value and what is allowed.
    """
    from ribbonopt.problem.loader import load_problem as _load

    return _load(path)


def analyse(problem, scenario: str | None = None):
    """The sagged operating point, the linearisation and the modes of one scenario.

    Parameters
    ----------
    problem : Problem
    scenario : str, optional
        A ``[[scenarios]]`` name; default the first (usually the empty deck).

    Returns
    -------
    ModelResult
        ``.modes.frequencies_hz`` (n,), ``.modes.shapes`` (n, n) over the plate angles,
        ``.damping_ratios`` (n,), ``.state_space`` (A: 2n × 2n, B: 2n × pairs in N,
        C: sensors × 2n in SI units), ``.op.midspan_sag_m``.
    """
    from ribbonopt.model.analysis import analyse_model

    return analyse_model(problem, scenario)


def identify(problem, records=(), **options):
    """Fit stiffness to the problem's measured frequencies and find, estimate and pair the
    modes of measurement records.

    Parameters
    ----------
    problem : Problem
    records : sequence of str or Path
        Hammer, release or ambient records, each in a format of
        :data:`ribbonopt.identify.readers.FORMATS` (recognised by content).
    **options
        ``configuration``, ``channel`` (any quantity: a strain channel is analysed by
        SSI), ``band_hz`` (low, high) in Hz, ``method`` ("auto", "decay" or "ssi"),
        ``modes`` (the modes identified, 1-based), ``kind`` ("auto", "hammer", "release",
        "forced" or "ambient"; default ``[identification] kind``), ``units`` (every
        column's unit, time first, for headerless text records), ``resample`` (interpolate jittered time stamps onto a uniform grid;
        default ``[identification] resample``), ``progress`` (callable taking a str).

    Returns
    -------
    IdentificationResult
        ``.frequency_fit``, ``.parameters`` (prior, posterior, identified or not, the
        value written), ``.modal_damping`` (model mode → ζ with its 95 % interval),
        ``.matches`` (each record against the model), ``.refused`` (a record does not
        match: write nothing), ``.updated_raw`` (the problem with what was identified),
        ``.missing``.
    """
    from ribbonopt.identify.stage import identify as _identify

    return _identify(problem, list(records), **options)


def tune(problem, *, certify: bool = True, progress=None):
    """Robust tuning of gain, delay and filter over the problem's pedestrian scenarios.

    Parameters
    ----------
    problem : Problem
    certify : bool
        Also run the held-out verification and the saturation (LMI) certificate.
    progress : callable, optional
        Called with the name of each stage as it starts.

    Returns
    -------
    TuningResult or MultiModeResult
        The single loop's (``TuningResult``): ``.params`` (gain N s/m, delay s, filter
        corners Hz), ``.worst_case_zeta1``, ``.zeta`` (scenarios × modes),
        ``.worst_scenario``, ``.loop`` (the force-loop model). With several
        ``target_modes``, the joint tuner's (``MultiModeResult``: ``.controller``,
        ``.worst_per_mode``; docs/multimode.md).
    """
    from ribbonopt.actuator.force_control import equivalent_loop
    from ribbonopt.control.tuner.tuning import tune as _tune

    return _tune(problem, equivalent_loop(problem).equivalent, progress=progress, certify=certify)


def tuned_controller(problem, result):
    """The tuned controller artefact of a :func:`tune` result (what ``tuning.json`` holds).

    Parameters
    ----------
    problem : Problem
        The problem the result was tuned on (its hash goes into the artefact).
    result : TuningResult
        What :func:`tune` returned.

    Returns
    -------
    TunedController
        ``.choice(problem)`` gives the loop on the problem's pairs and sensors;
        ``.document`` is the JSON written to tuning.json; ``.content_sha256``.
    """
    from ribbonopt.control.controller import TunedController, tuning_document

    return TunedController.from_json(tuning_document(problem, result), "ribbonopt.api")


def read_tuning(path: str | Path):
    """A tuning file (``tuning.json``, as ``ribbonopt tune`` or a study writes it), checked
    against its schema.

    Parameters
    ----------
    path : str or Path
        The file, e.g. ``results/tub_setup_a/tuning.json``.

    Returns
    -------
    TunedController
        As :func:`tuned_controller` returns it; ``.check_problem(problem)`` says whether it
        was tuned for ``problem``, ``.document`` holds every figure the file records.
    """
    from ribbonopt.control.controller import read_tuned_controller

    return read_tuned_controller(path)[0]


def simulate(problem, controller=None, load: str = "walk", *, backend: str = "c", noise_rms_m_per_s2: float | None = None,
             **case):
    """Nonlinear closed-loop simulation of one load case, uncontrolled and controlled.

    Parameters
    ----------
    problem : Problem
    controller : TunedController or Controller or None
        None simulates the passive controller (pre-tension only) as "controlled".
    load : {"free", "walk", "run", "jump", "crowd"}
    backend : {"c", "python"}
        The compiled loop (needs a C compiler) or the Python reference (a modal bridge with
        inertial actuators is simulated in Python, its actuators' stroke and force in the metrics).
    noise_rms_m_per_s2 : float, optional
        Accelerometer noise; default the problem's ``[simulation]``.
    **case
        LoadCase fields: ``duration_s``, ``pacing_hz``, ``speed_m_per_s``, ``position_m``,
        ``traffic_class``, ``group_size``, ``initial_mode``, ``initial_amplitude_m``.

    Returns
    -------
    SimulationResult
        ``.run("uncontrolled")`` and ``.run("controlled")`` with ``.metrics``
        (peak acceleration m/s², comfort class, muscle force range) and ``.series``.
    """
    from ribbonopt.control.controller import TunedController
    from ribbonopt.simulate.loads import load_cases, validate
    from ribbonopt.simulate.simulators import simulator_for

    choice = controller.choice(problem) if isinstance(controller, TunedController) else controller
    duration = case.pop("duration_s", None)
    lc = load_cases(problem, (load,), duration_s=duration, **case)[0]
    validate(lc, problem.bridge.length_m, source="ribbonopt.api.simulate")
    noise = problem.simulation.sensor_noise_m_per_s2 if noise_rms_m_per_s2 is None else noise_rms_m_per_s2
    return simulator_for(problem, choice, backend=backend, noise_rms_m_per_s2=noise,
                         seed=problem.simulation.seed).simulate(lc)


def export(problem, controller=None, *, out: str | Path | None = None, verify: bool = True, target: str = "host",
           delay_line: str | None = None):
    """The C controller package.

    Parameters
    ----------
    problem : Problem
    controller : TunedController or None
        None exports the passive controller.
    out : str or Path, optional
        Write the package there (one folder swap, checked against its manifest).
    verify : bool
        Re-verify the tuned controller first, as ``ribbonopt export`` does.
    target : str
        ``"host"``, ``"cortex-m4f"`` or ``"cortex-m7"`` (docs/codegen.md). With ``out``, an
        embedded target's package is cross-compiled and measured when the toolchain is here.
    delay_line : str, optional
        ``"real"`` or ``"q15"``; default: the target's (q15 on Cortex-M).

    Returns
    -------
    ExportResult
        ``.files`` (name → text), ``.config`` (the runtime numbers), ``.manifest``.
    """
    from ribbonopt.codegen.export import export_controller

    choice = None
    if controller is not None:
        from ribbonopt.codegen.verify import verified_choice

        choice = verified_choice(problem, controller) if verify else controller.choice(problem)
    if out is None:
        return export_controller(problem, choice, None, target=target, ring_format=delay_line)
    from ribbonopt.stages.export import write_export

    return write_export(problem, Path(out), choice, None, target=target, ring_format=delay_line)


def control_loops(problem, controller, scenario: str | None = None):
    """The bridge, the sampled plant, the controller and the open and closed loops of one
    scenario as python-control ``StateSpace`` objects (delays as states, ``dt`` = Ts).

    Needs the optional extra: ``pip install 'ribbonopt[control]'``.

    Parameters
    ----------
    problem : Problem
    controller : TunedController
        From :func:`tuned_controller` or ``read_tuned_controller(path)[0]``; its force-loop
        model and loop weights are used.
    scenario : str, optional
        A scenario of the problem by name; default the empty deck.

    Returns
    -------
    ControlLoops
        ``.bridge`` (continuous, pair tension N → sensor accelerations m/s²), ``.plant``
        (sampled at Ts with the force loop), ``.controller`` (filter and delay line as
        states), ``.closed`` (the runtime's loop); the open loop L = −K∘P in python-control's
        negative-feedback convention as ``.open_ss`` (StateSpace: ``control.feedback(open_ss,
        1)`` is ``.closed``) and ``.open`` (FrequencyResponseData on the tuner's grid, which
        ``control.margin`` reads as tuning.json's margins to instability); discrete systems
        carry ``dt`` = Ts s.
    """
    from ribbonopt.interop.python_control import control_loops as _loops

    return _loops(problem, controller.choice(problem), controller.force_loop, scenario)


def write_mat(path: str | Path, problem, controller, scenario: str | None = None) -> Path:
    """The matrices of :func:`control_loops` (bridge, sampled plant, controller) as a MATLAB
    ``.mat`` file: ``ss(s.A, s.B, s.C, s.D, s.Ts)`` rebuilds each, with its signal names.

    Parameters
    ----------
    path : str or Path
        Where to write (atomically).
    problem : Problem
    controller : TunedController
        From :func:`tuned_controller` or :func:`read_tuning`.
    scenario : str, optional
        A scenario of the problem by name; default the empty deck.

    Returns
    -------
    Path
        The file written.
    """
    from ribbonopt.interop.matlab import write_mat as _write
    from ribbonopt.interop.python_control import loop_matrices

    return _write(path, loop_matrices(problem, controller.choice(problem), controller.force_loop, scenario))
