"""``ribbonopt study``: the whole chain, stage by stage, resumable.

model → identify (when the problem carries measured frequencies or decay records are
given) → actuator → tune → simulate (the standard load cases) → export → report.

Every stage is the stage function the corresponding ``ribbonopt`` command calls
(:mod:`ribbonopt.stages`), so a study writes exactly what the single commands write.
After identification the later stages work on the design: the problem with the
identified bridge (``study/<name>.design.toml``, named ``<name>_study``), whose results
(actuator, tuning, simulations, package) go to its own folder ``results/<name>_study/``,
so the problem's own stage commands (``ribbonopt tune`` on the problem file, which write
``results/<name>/``) and the study never overwrite each other. The study's model,
identification, cache, summary and report stay in ``results/<name>/``.
"""

from __future__ import annotations

import json
import logging
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from ribbonopt.control.controller import MULTIMODE_KIND, read_tuned_controller
from ribbonopt.errors import DesignGoalError, ProblemError
from ribbonopt.identify.artefact import read_identification_record
from ribbonopt.io.atomic import write_text
from ribbonopt.model.artefact import read_model_record
from ribbonopt.simulate.artefact import read_simulation_summary
from ribbonopt.simulate.verdict import Verdict, study_verdict
from ribbonopt.study.cache import StageCache, file_digest, stage_key

log = logging.getLogger(__name__)

__all__ = ["StudyResult", "run_study", "study_cases", "STAGES", "design_name", "design_raw", "IDENTIFIED_TUNING_KEYS", "HOST_CHECK_FILE"]

#: The study's record of the exported C run against its twin (beside controller/, not in the package).
HOST_CHECK_FILE = "host_check.json"

STAGES = ("model", "identify", "actuator", "tune", "simulate", "export", "report")

#: Problem sections each stage reads (besides the stages upstream of it).
_READS = {
    "model": ("bridge", "damping", "handrail", "actuators", "sensors", "measurements", "scenarios", "muscle"),
    "identify": ("bridge", "damping", "handrail", "actuators", "sensors", "measurements", "identification", "muscle"),
    "actuator": ("muscle", "force_control", "actuators", "bridge", "damping", "handrail", "sensors"),
    "tune": None,  # the whole design problem (its hash, as tuning.json records it)
    "simulate": ("simulation", "runtime", "controller"),
    "export": ("runtime",),
    "report": ("study",),  # the comfort goal the verdict holds the cases to
}


@dataclass
class StudyResult:
    problem: str
    folder: Path
    stages: dict = field(default_factory=dict)  # stage → {"status": computed|cached|skipped, "seconds": …}
    summary: dict = field(default_factory=dict)
    #: per load case of the design code: limit, peaks, classes, pass/fail, actuator limits
    #: (ribbonopt.simulate.verdict); None when nothing was simulated
    verdict: Verdict | None = None
    design_folder: Path | None = None  # the design's results (the study's folder unless it identified)
    design_file: str | None = None  # the problem file the design stages ran on

    def to_json(self) -> dict:
        return {"verdict": None if self.verdict is None else self.verdict.to_json(), "problem": self.problem,
                "folder": str(self.folder), "design_folder": str(self.design_folder or self.folder),
                "design_file": self.design_file, "stages": self.stages, "summary": self.summary}


def _sections(raw: dict, names) -> dict:
    return {k: raw.get(k) for k in names}


def _outputs(folder: Path, sub: str, relative_to: Path | None = None) -> list[str]:
    """Every file a stage wrote under ``<folder>/<sub>/``, relative to the study's folder."""
    base = folder / sub
    rel = relative_to or folder
    return sorted(os.path.relpath(p, rel) for p in base.rglob("*") if p.is_file())


#: [tuning] keys the identification declares from its intervals (identify/stage.py): the
#: design carries them, so the tuner bears the identified uncertainty
IDENTIFIED_TUNING_KEYS = ("prestress_range_N", "bearing_stiffness_range_N_per_m", "mass_scale_range")


def design_name(problem_name: str) -> str:
    """The name, and results folder, of a study's design (the problem with the identified
    bridge): apart from the problem's own ``results/<name>/`` and from the
    ``<name>_identified`` that ``ribbonopt identify`` writes."""
    return f"{problem_name}_study"


def design_raw(raw: dict, identified: dict, declared: dict | None = None) -> dict:
    """The problem the study designs on: today's file (``raw``) with the identified
    ``[bridge]`` and ``[damping]``, named apart (:func:`design_name`), and the identified
    parameters' posterior intervals in today's ``[tuning]`` ranges, so the controller is
    tuned for what the data leave open (editing e.g. ``[simulation]`` later reaches the
    later stages without re-identifying).

    ``declared``: the posterior ranges (identification.json ``declared_uncertainty``),
    each joined with the range today's file declares; without it, the ranges the
    identified file carries (identify joined them already). The multivariable tuning does
    not take plant uncertainty yet: there the ranges are left out."""
    from ribbonopt.identify.parameters import join_ranges

    tuning = dict(raw.get("tuning") or {})
    if list(tuning.get("target_modes", [1])) == [1]:
        if declared is None:
            tuning.update({k: v for k, v in (identified.get("tuning") or {}).items() if k in IDENTIFIED_TUNING_KEYS})
        else:
            tuning = join_ranges(declared, tuning)
    out = {**raw, "name": design_name(str(raw.get("name", "problem"))), "bridge": identified["bridge"]}
    if "damping" in identified:  # a modal bridge's damping is in its [bridge]
        out["damping"] = identified["damping"]
    if tuning:
        out["tuning"] = tuning
    return out


def run_study(problem_path: str, results_base: str = "results", *, decay_files=(), force: bool = False,
              progress=None, figures: bool | str = True) -> StudyResult:
    """Run (or resume) the study of ``problem_path``; ``figures``: False, True (png) or a
    format of :data:`~ribbonopt.io.atomic.FIGURE_FORMATS` (a figure-less run, or another
    format, has keys of its own: its stages are recomputed)."""
    from ribbonopt.io.results_owner import check_owner, claim
    from ribbonopt.problem.hashing import problem_hash
    from ribbonopt.problem.loader import load_problem

    from ribbonopt.io.atomic import figure_file, figure_format

    say = progress or (lambda stage, status: None)
    fmt = figure_format(figures)
    problem = load_problem(problem_path)
    modal = problem.bridge.kind == "modal"
    if modal and problem.inertial is None:
        raise ProblemError("the study of a modal bridge is written for inertial actuators ([actuator] kind = "
                           "\"inertial\"); muscle pairs on a modal bridge run 'ribbonopt model' and 'tune'",
                           file=problem.source_file, key="actuator.kind")
    folder = Path(results_base) / problem.name
    check_owner(folder, problem.name, problem.source_file)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ProblemError(f"cannot create output folder {folder}: {exc.strerror}") from None
    cache = StageCache(folder)
    res = StudyResult(problem.name, folder)
    log = []
    keys: dict[str, str] = {}
    where = {"folder": folder}  # the design's results folder, once known

    def final_key(name: str, key: str) -> str:
        if fmt is None:  # a figure-less run is cached apart, so the next full run draws them
            return stage_key(name, key, "no figures")
        if fmt != "png":  # so is another format (png's keys stay what they were)
            return stage_key(name, key, f"figures {fmt}")
        return key

    def stage(name: str, key: str, action, outputs_of) -> None:
        key = final_key(name, key)
        keys[name] = key
        if not force and cache.fresh(name, key):
            res.stages[name] = {"status": "cached", "seconds": 0.0}
            say(name, "cached")
            return
        say(name, "running")
        t0 = time.perf_counter()
        action()
        summary = _summarise(name, folder if name in ("model", "identify") else where["folder"])
        log.append(f"{name}: computed in {time.perf_counter() - t0:.1f} s; {json.dumps(summary, default=str)[:2000]}")
        cache.record(name, key, outputs_of(), summary)
        res.stages[name] = {"status": "computed", "seconds": time.perf_counter() - t0}
        say(name, "done")

    def skip(name: str, why: str) -> None:  # a stage that does not apply to this bridge or actuator
        res.stages[name] = {"status": "skipped", "seconds": 0.0, "reason": why}
        keys[name] = stage_key(name, "skipped", why)
        say(name, "skipped")

    def _named(name: str) -> str:  # a stage's file, a figure in the run's format
        return str(figure_file(name, fmt)) if fmt and name.endswith(".png") else name

    raw = problem.raw
    from ribbonopt.io.read import MAX_RECORD_BYTES, check_user_file

    for f in decay_files:  # before they are hashed: a FIFO would block the hash
        check_user_file(f, "decay record", max_bytes=MAX_RECORD_BYTES)
    decay_digests = [file_digest(f) for f in decay_files]

    from ribbonopt.stages.actuator import write_force_loop_response
    from ribbonopt.stages.identify import write_identification
    from ribbonopt.stages.model import MODEL_FILES, write_model
    from ribbonopt.stages.simulate import write_simulations
    from ribbonopt.stages.tune import tuning_outputs, write_tuning

    stage("model", stage_key("model", _sections(raw, _READS["model"])), lambda: write_model(problem, folder, figures=figures),
          lambda: [f for f in map(_named, MODEL_FILES) if (folder / f).is_file()])

    design, dfolder = problem, folder
    # a modal bridge's measured frequencies are only compared: it identifies damping, from records
    if decay_files or (problem.frequency_measurements and not modal):
        conf = problem.identification.configuration or problem.compare_with
        if conf is not None or decay_files:
            key = stage_key("identify", _sections(raw, _READS["identify"]), decay_digests)
            ident_toml = folder / "study" / f"{problem.name}.identified.toml"

            def do_identify():
                from ribbonopt.io.toml_write import dumps

                ident = write_identification(problem, folder, decay_files, figures=figures)
                if ident.refused:
                    raise DesignGoalError("identification refused: " + "; ".join(ident.missing))
                write_text(ident_toml, dumps(ident.updated_raw, ident.updated_header))

            stage("identify", key, do_identify,
                  lambda: _outputs(folder, "identification") + [str(ident_toml.relative_to(folder))])
            import tomllib

            from ribbonopt.io.toml_write import dumps

            record = read_identification_record(folder, missing_ok=True)
            declared = None if record is None else record.document.get("declared_uncertainty") or {}
            design_file = folder / "study" / f"{problem.name}.design.toml"
            text = dumps(design_raw(raw, tomllib.loads(ident_toml.read_text()), declared),
                         f"{design_name(problem.name)}: {problem.source_file} with the identified [bridge] and "
                         "[damping] and the identified parameters' intervals in [tuning] (written by 'ribbonopt "
                         f"study'; its results are in {design_name(problem.name)}/)")
            dfolder = Path(results_base) / design_name(problem.name)
            check_owner(dfolder, design_name(problem.name), str(design_file))
            if not design_file.exists() or design_file.read_text() != text:
                write_text(design_file, text)
            design = load_problem(design_file)
    where["folder"] = dfolder
    draw = design.raw
    rel = (lambda names: [os.path.relpath(dfolder / n, folder) for n in map(_named, names) if (dfolder / n).is_file()])

    def do_simulate():
        from ribbonopt.codegen.verify import load_verified_controller
        from ribbonopt.control.controller import TUNING_FILE

        path = dfolder / TUNING_FILE
        choice, _ = load_verified_controller(design, path)
        if ahead is not None:
            ahead.result()  # the simulator's libraries, compiled while the tune stage ran
        # each case also at every vertex of the declared uncertainty of the bridge (a line per vertex)
        write_simulations(design, dfolder, study_cases(design), choice, f"tuning {path}", figures=figures,
                          progress=lambda s: say("simulate", f"running: {s}"))

    def do_tune():
        if design is not problem:  # the report shows the fitted model's modes
            write_model(design, dfolder, figures=figures)
        write_tuning(design, dfolder, progress=tune_progress, figures=figures)

    if design.inertial is not None:
        skip("actuator", "an inertial actuator: no force loop to measure (its model is the tuner's plant)")
    else:
        stage("actuator", stage_key("actuator", _sections(draw, _READS["actuator"])),
              lambda: write_force_loop_response(design, dfolder, figures=figures),
              lambda: _outputs(dfolder, "actuator", folder))
    from ribbonopt.control.tuner.progress import StageCounter
    from ribbonopt.stages.tune import tuning_plan

    tune_counter = StageCounter(tuning_plan(design))

    def tune_progress(inner: str) -> None:  # the tune stage takes minutes: say where it is
        k, n = tune_counter(inner)
        say("tune", f"running: {inner} ({k} of {n})")

    tune_key = stage_key("tune", problem_hash(design), keys["actuator"])
    # a tuning to run means simulations to run after it: compile their plant and the
    # passive loop on the second core meanwhile (a first study's longest wait after the tuning)
    ahead = None
    if not modal and (force or not cache.fresh("tune", final_key("tune", tune_key))):
        from ribbonopt.simulate.case import prebuild_simulator

        ahead = prebuild_simulator(design)
    stage("tune", tune_key, do_tune,
          lambda: rel(["tuning.json", *tuning_outputs(design), *(MODEL_FILES if design is not problem else ())]))
    stage("simulate", stage_key("simulate", keys["tune"], _sections(draw, _READS["simulate"])), do_simulate,
          lambda: _outputs(dfolder, "simulation", folder))
    stage("export", stage_key("export", keys["tune"], _sections(draw, _READS["export"])),
          lambda: _export_and_time(design, dfolder),
          lambda: _outputs(dfolder, "controller", folder) + rel([HOST_CHECK_FILE]))
    stage("report", stage_key("report", *[keys[k] for k in keys], _sections(draw, _READS["report"])),
          lambda: _write_report(design, dfolder, folder, fmt or "png"), lambda: ["report.html"])
    if log:
        write_text(folder / "study" / "study.log", "\n".join(log) + "\n")
    res.summary = {s: cache.summary(s) for s in STAGES if s in cache.entries}
    sim = read_simulation_summary(dfolder, missing_ok=True)
    if sim is not None:
        res.verdict = study_verdict(list(sim.cases.values()), design.simulation.code_options(),
                                    design.study.comfort_goal)
    res.design_folder = dfolder
    res.design_file = design.source_file
    from ribbonopt.io.atomic import write_json

    write_json(folder / "study" / "summary.json", res.to_json())
    claim(folder, problem.name, problem.source_file)
    claim(dfolder, design.name, design.source_file)
    return res


def study_cases(design) -> list:
    """The load cases a study simulates: the design code's standard set; on a modal bridge
    under HiVoSS the crowd of each traffic class TC1–TC3, the comfort question a designer
    of a new footbridge asks (the plate chain keeps its file's one class)."""
    from ribbonopt.simulate.loads import load_cases
    from ribbonopt.simulate.modal_comfort import TRAFFIC_CLASSES_CHECKED

    cases = load_cases(design)
    if design.bridge.kind != "modal" or design.simulation.design_code != "hivoss":
        return cases
    rest = [c for c in cases if c.kind != "crowd"]
    return rest + [c for tc in TRAFFIC_CLASSES_CHECKED for c in load_cases(design, ("crowd",), traffic_class=tc)]


def _export_and_time(design, folder: Path) -> None:
    """Export, then compile the package and hold it against its twin and time its step."""
    import numpy as np

    from ribbonopt.codegen.build import HostController, compile_shared
    from ribbonopt.codegen.timing import median_step_ns
    from ribbonopt.codegen.twin import ControllerTwin
    from ribbonopt.codegen.verify import load_verified_controller
    from ribbonopt.control.controller import TUNING_FILE
    from ribbonopt.io.atomic import write_json
    from ribbonopt.stages.export import write_export

    from ribbonopt.codegen.build import NO_COMPILER_HINT, find_compiler

    choice, sha = load_verified_controller(design, folder / TUNING_FILE)
    if find_compiler() is None:
        log.warning("no C compiler: the package is exported unchecked, without the host check against its twin "
                    "(%s)", NO_COMPILER_HINT)
        write_export(design, folder / "controller", choice, sha, compile_check=False)
        return
    exp = write_export(design, folder / "controller", choice, sha)
    files, cfg, man = exp.files, exp.config, exp.manifest
    twin = ControllerTwin(cfg, design.muscle)
    host = HostController(compile_shared(files), cfg.n_sensors, cfg.n_muscles)
    n = 20000
    rng = np.random.default_rng(0)
    t = np.arange(n) * cfg.sample_time_s
    acc = 0.5 * np.sin(2 * np.pi * 1.33 * t)[:, None] + 0.01 * rng.standard_normal((n, cfg.n_sensors))
    if cfg.inertial:
        _inertial_host_check(folder, files, man, twin, host, acc)
        return
    F = np.full((n, cfg.n_muscles), 0.5 * cfg.pretension_pair_N[0]) + rng.standard_normal((n, cfg.n_muscles))
    P = np.full((n, cfg.n_muscles), 2.4e5) + 100 * rng.standard_normal((n, cfg.n_muscles))
    K = np.full((n, cfg.n_muscles), design.muscle.operating_contraction_pct)
    tick = np.arange(n, dtype=np.uint32)
    s_c, r_c, st_c = host.run(tick, acc, F, P, K)
    worst = 0.0
    for k in range(n):
        o = twin.step(int(tick[k]), acc[k], F[k], P[k], K[k])
        worst = max(worst, float(np.max(np.abs(np.array(o.spool) - s_c[k]))))
        if o.status != st_c[k]:
            raise RuntimeError(f"the C controller and its twin disagree on the status at step {k}")
    if worst > 1e-12:
        raise RuntimeError(f"the C controller and its twin differ by {worst:.3g} on the spool")
    # beside the package, not in it: export --check holds the package to its manifest
    write_json(folder / HOST_CHECK_FILE,
               {"twin_steps": n, "max_spool_difference": worst, "median_step_ns": median_step_ns(files),
                "state_bytes_double": man["state_bytes_double"]})


def _inertial_host_check(folder: Path, files, man: dict, twin, host, acc) -> None:
    """The C package of inertial actuators against its twin: every command bit for bit."""
    import numpy as np

    from ribbonopt.codegen.timing import median_step_ns
    from ribbonopt.io.atomic import write_json

    n = acc.shape[0]
    tick = np.arange(n, dtype=np.uint32)
    cmd, _, st = host.run_inertial(tick, acc, len(twin.cfg.gain_Ns_per_m))
    worst = 0.0
    for k in range(n):
        o = twin.step(int(tick[k]), acc[k])
        worst = max(worst, float(np.max(np.abs(np.array(o.command_N) - cmd[k]))))
        if o.status != st[k]:
            raise RuntimeError(f"the C controller and its twin disagree on the status at step {k}")
    if worst != 0.0:
        raise RuntimeError(f"the C controller and its twin differ by {worst:.3g} N on the command")
    write_json(folder / HOST_CHECK_FILE,
               {"twin_steps": n, "max_command_difference_N": worst, "median_step_ns": median_step_ns(files),
                "state_bytes_double": man["state_bytes_double"]})


def _summarise(stage: str, folder: Path) -> dict:
    """The headline of a stage's artefact, read through that artefact's one reader."""
    if stage == "model":
        m = read_model_record(folder, missing_ok=True)
        return {} if m is None else {"frequencies_hz": list(m.frequencies_hz), "midspan_sag_m": m.midspan_sag_m}
    if stage == "identify":
        i = read_identification_record(folder, missing_ok=True)
        return {} if i is None else {"fitted": i.fitted or None, "ci95": {k: list(v) for k, v in i.ci95.items()} or None,
                                     "modal_damping": {str(k): v for k, v in i.modal_damping.items()}}
    if stage == "tune":
        if not (folder / "tuning.json").is_file():
            return {}
        t = read_tuned_controller(folder / "tuning.json")[0].document
        if (t.get("loop") or {}).get("kind") == MULTIMODE_KIND:  # several target modes: each target's worst case
            w, modes = t["worst_case"], t["loop"]["target_modes"]  # per_mode: every mode, 1-based
            return {"target_modes": modes, "worst_case_zeta_per_target_mode": [w["per_mode"][m - 1] for m in modes],
                    "open_loop_zeta_per_target_mode": [w["open_loop_per_mode"][m - 1] for m in modes],
                    "channels": [{k: c.get(k) for k in ("mode", "gain_Ns_per_m", "delay_s", "variant")}
                                 for c in t["controller"]["channels"]]}
        return {k: t.get(k) for k in ("gain_Ns_per_m", "delay_s", "variant", "open_loop_zeta1", "nominal_zeta1",
                                       "worst_case_zeta1", "certified_sector")}
    if stage == "simulate":
        s = read_simulation_summary(folder, missing_ok=True)
        if s is None:
            return {"cases": {}}
        return {"cases": {c: {r: s.comfort_class(c, r) for r in s.cases[c]["runs"]} |
                          {"peak_uncontrolled": s.peak(c, "uncontrolled"), "peak_controlled": s.peak(c, "controlled")}
                          for c in s.cases}}
    if stage == "export":
        return _host_check(folder)
    return {}


def _host_check(folder: Path) -> dict:
    """The study's own record of the C-against-twin run (host_check.json beside controller/)."""
    try:
        return json.loads((folder / HOST_CHECK_FILE).read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return {}


def _write_report(design, design_folder: Path, folder: Path, fmt: str) -> None:
    from ribbonopt.report.design_report import design_report

    write_text(folder / "report.html", design_report(design, design_folder, study_folder=folder, figure_format=fmt))
