#!/usr/bin/env bash
# Issue 35's measurement: the README's test command on this machine, first alone, then
# beside one CPU-bound job (a Python busy loop), with the load averages before and after,
# the wall and CPU seconds of each run and the ratio of the two wall times.
#
#   tests/measure_suite.sh [pytest arguments after the README's command]
#
# Exit 0 when the targets hold (alone <= 180 s, beside the job <= 1.5 x alone), 1 when one
# is missed, 2 when a run failed. Run it on an otherwise idle machine: the first run's
# load average says whether it was. Per-test CPU seconds: results/suite-cpu-{alone,beside}.tsv.
set -uo pipefail
cd "$(dirname "$0")/.."
export PYTHONPATH=$PWD${PYTHONPATH:+:$PYTHONPATH}  # this tree's code, also in the CLI subprocesses
TESTS=(python3 -m pytest -q -n auto --dist loadfile -p no:cacheprovider)
mkdir -p results
load() { cut -d' ' -f1-3 /proc/loadavg; }

run() {  # NAME: one run of the README's command; sets WALL and CPU, prints a line
    local name=$1 cpu_file="results/suite-cpu-$1.tsv" log="results/suite-$1.log" t0 t1 rc before after
    shift
    rm -f "$cpu_file"
    before=$(load)
    t0=$(date +%s.%N)
    RIBBONOPT_TEST_CPU=$cpu_file /usr/bin/time -f "%U %S" -o "results/suite-$name.time" \
        "${TESTS[@]}" "$@" >"$log" 2>&1
    rc=$?
    t1=$(date +%s.%N)
    after=$(load)
    WALL=$(python3 -c "print(f'{$t1 - $t0:.1f}')")
    CPU=$(python3 -c "u, s = map(float, open('results/suite-$name.time').read().split()[-2:]); print(f'{u + s:.0f}')")
    echo "$name: $(tail -n 1 "$log" | tr -d '=') | wall ${WALL} s | CPU ${CPU} s (user + sys)" \
         "| load before ${before} | after ${after}"
    return $rc
}

echo "machine: $(nproc) cores; $(python3 -c 'import xdist; print("pytest-xdist", xdist.__version__)')"
run alone "$@" || { echo "the run alone failed: results/suite-alone.log" >&2; exit 2; }
alone=$WALL
python3 -c 'while True: pass' &
job=$!
trap 'kill "$job" 2>/dev/null' EXIT
sleep 5  # let the job show in the load average
run beside "$@" || { echo "the run beside the job failed: results/suite-beside.log" >&2; exit 2; }
beside=$WALL
kill "$job" 2>/dev/null
python3 - "$alone" "$beside" <<'EOF'
import sys

alone, beside = map(float, sys.argv[1:])
ratio = beside / alone
print(f"alone {alone:.1f} s (target <= 180 s), beside one CPU-bound job {beside:.1f} s: "
      f"ratio {ratio:.2f} (target <= 1.5)")
sys.exit(0 if alone <= 180 and ratio <= 1.5 else 1)
EOF
