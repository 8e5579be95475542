"""Do two versions of ribbonopt report the same figures? (issue 39: speed without change.)

``python tests/tools/same_outputs.py run ROOT OUT``: with ``PYTHONPATH=ROOT`` (a checkout,
for example ``git archive 3171ec8`` unpacked), run the commands of :data:`CASES` as
subprocesses into OUT: ``tune`` on set-ups A and B and the three-mode problem (everything
on but the figures), ``identify`` on a 12 s × 3 ch × 7.3 kHz hammer record (LabVIEW
.lvm) and on the model's own synthetic free decay, and ``simulate`` of set-up A's tuned
design walking and crowded, and ``export`` of set-up A's and the three-mode design (their
C sources compare with ``diff -r``; the manifests here, whose ``tuning_sha256`` is the hash
of tuning.json's bytes, run times included).

``python tests/tools/same_outputs.py compare OUT_A OUT_B``: every JSON file the two runs
wrote, field by field; exit 1 on any difference. Numbers are compared bitwise (the JSON
text of a float is its shortest round-trip repr, so equal text is equal bits); fields
that are times of the run itself (:data:`VOLATILE`) and the folders' paths are skipped.
Where numbers differ, the largest relative difference is printed with the field.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

#: keys whose values are wall-clock times or paths of the run, not figures of the design
VOLATILE = {"time_scan_s", "time_optimisation_s", "time_total_s", "elapsed_s", "created", "written_at", "source_file",
            "problem_file", "results", "folder", "path", "timing_s", "hostname", "version", "ribbonopt_version",
            "wall_time_s", "seconds"}

#: (name, problem, extra arguments) per command; {out} is the run's folder
CASES = [
    ("tune_a", ["tune", "problems/tub_setup_a.toml", "--no-figures"]),
    ("tune_b", ["tune", "problems/tub_setup_b.toml", "--no-figures"]),
    ("tune_b3", ["tune", "problems/tub_setup_b_three_modes.toml", "--no-figures"]),
    ("identify_hammer", ["identify", "problems/tub_setup_a.toml", "--record", "{out}/hammer.lvm", "--no-figures"]),
    ("synth_decay", ["identify", "problems/tub_setup_a.toml", "--synthetic-decay", "{out}/decay.csv", "--seed", "3"]),
    ("identify_decay", ["identify", "problems/tub_setup_a.toml", "--record", "{out}/decay.csv", "--no-figures"]),
    ("simulate_walk", ["simulate", "problems/tub_setup_a.toml", "--load", "walk", "--duration", "20", "--no-figures",
                       "--tuning", "{out}/tune_a/tub_setup_a/tuning.json"]),
    ("export_a", ["export", "problems/tub_setup_a.toml", "--tuning", "{out}/tune_a/tub_setup_a/tuning.json",
                  "--out", "{out}/export_a_pkg"]),
    ("export_b3", ["export", "problems/tub_setup_b_three_modes.toml", "--tuning",
                   "{out}/tune_b3/tub_setup_b_three_modes/tuning.json", "--out", "{out}/export_b3_pkg"]),
    ("simulate_crowd", ["simulate", "problems/tub_setup_a.toml", "--load", "crowd", "--duration", "20", "--no-figures",
                        "--tuning", "{out}/tune_a/tub_setup_a/tuning.json"]),
]


def _hammer_record(out: Path) -> None:
    """The benchmark's hammer record (benchmarks/bench_identify.py), from the tree run."""
    from ribbonopt.labdata.accuracy import hammer_case, small_system
    from ribbonopt.labdata.files import write_record

    h = hammer_case(small_system(), 20, 0)
    write_record(out / "hammer.lvm", h.t_s, h.data, h.channels, "lvm-comma-one")


def run(root: Path, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, PYTHONPATH=str(root), MPLBACKEND="Agg")
    subprocess.run([sys.executable, __file__, "_hammer", str(out)], env=env, cwd=root, check=True)
    for name, argv in CASES:
        argv = [a.format(out=out) for a in argv]
        t0 = time.perf_counter()
        place = [] if argv[0] == "export" else ["--results", str(out / name)]  # export writes to its --out
        r = subprocess.run([sys.executable, "-m", "ribbonopt.cli.main", "-q", *argv, *place],
                           env=env, cwd=root, capture_output=True, text=True)
        (out / f"{name}.rc").write_text(f"{r.returncode}\n")
        print(f"{name}: exit {r.returncode}, {time.perf_counter() - t0:.1f} s", flush=True)


def _walk(a, b, where: str, diffs: list):
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k in VOLATILE:
                continue
            if k not in a or k not in b:
                diffs.append((where + "." + k, "only in one", math.inf))
            else:
                _walk(a[k], b[k], f"{where}.{k}", diffs)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            diffs.append((where, f"length {len(a)} against {len(b)}", math.inf))
        else:
            for i, (x, y) in enumerate(zip(a, b)):
                _walk(x, y, f"{where}[{i}]", diffs)
    elif isinstance(a, float) and isinstance(b, float):
        if repr(a) != repr(b):  # bitwise (nan == nan here)
            rel = abs(a - b) / max(abs(a), abs(b), 1e-300) if math.isfinite(a) and math.isfinite(b) else math.inf
            diffs.append((where, f"{a!r} against {b!r}", rel))
    elif a != b or type(a) is not type(b):
        if isinstance(a, str) and isinstance(b, str) and "/" in a and a.split("/")[-1] == b.split("/")[-1]:
            return  # the same file in the other run's folder
        diffs.append((where, f"{str(a)[:80]!r} against {str(b)[:80]!r}", math.inf))


def compare(a: Path, b: Path) -> int:
    files = sorted({p.relative_to(a) for p in a.rglob("*.json")} | {p.relative_to(b) for p in b.rglob("*.json")})
    rcs = sorted({p.relative_to(a) for p in a.glob("*.rc")})
    bad = 0
    for rc in rcs:
        if (a / rc).read_text() != (b / rc).read_text():
            print(f"{rc}: exit status {(a / rc).read_text().strip()} against {(b / rc).read_text().strip()}")
            bad += 1
    numbers = 0
    for f in files:
        if not (a / f).exists() or not (b / f).exists():
            print(f"{f}: written by one run only")
            bad += 1
            continue
        ja, jb = json.loads((a / f).read_text()), json.loads((b / f).read_text())
        diffs: list = []
        _walk(ja, jb, "", diffs)
        numbers += _count_numbers(ja)
        if diffs:
            bad += 1
            worst = max(diffs, key=lambda d: d[2])
            print(f"{f}: {len(diffs)} field(s) differ; largest: {worst[0]} {worst[1]} (relative {worst[2]:.2g})")
            for d in diffs[:10]:
                print(f"    {d[0]}: {d[1]}")
        else:
            print(f"{f}: identical, field by field")
    print(f"{len(files)} JSON files, {numbers} numbers: " + ("all bitwise equal" if not bad else f"{bad} differ"))
    return 1 if bad else 0


def _count_numbers(x) -> int:
    if isinstance(x, dict):
        return sum(_count_numbers(v) for v in x.values())
    if isinstance(x, list):
        return sum(_count_numbers(v) for v in x)
    return int(isinstance(x, (int, float)) and not isinstance(x, bool))


if __name__ == "__main__":
    cmd, *rest = sys.argv[1:]
    if cmd == "_hammer":
        _hammer_record(Path(rest[0]))
    elif cmd == "run":
        run(Path(rest[0]).resolve(), Path(rest[1]).resolve())
    elif cmd == "compare":
        sys.exit(compare(Path(rest[0]), Path(rest[1])))
    else:
        sys.exit(__doc__)
