#!/usr/bin/env bash
# Benchmarks (never run by the tests), each comparison side by side in one run.
#   scripts/bench.sh [--quick | --full | --studies]   (--help: bench/bench_args.py)
#   scripts/bench.sh --soak [bench/soak.py options]   (only the soak, niced; hours)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
# shellcheck disable=SC1091
. "$here/lib/help.sh"
soak=0
if [ "${1:-}" = "--soak" ]; then
  soak=1; shift; mode=soak      # the rest are bench/soak.py's options (its --help)
else
  dps_help_if_asked scripts/bench.sh bench/bench_args.py -- "$@"
  mode="$(dps_stdlib_python bench/bench_args.py "$@")" || exit 2
fi
sim_steps=87000; core_steps=3000; ctrl_steps=3000; loop_steps=10000; rec_seconds=10; alloc_steps=3000
live_steps=5000; live_paced=300
case "$mode" in
  quick) sim_steps=20000; core_steps=1000; ctrl_steps=1000; loop_steps=3000; rec_seconds=5; alloc_steps=500; live_steps=1000; live_paced=100;;
  full) loop_steps=87000;;
esac
DPS_SETUP_QUIET=1 "$here/setup.sh"
# shellcheck disable=SC1091
. "$here/env.sh"
cd "$DPS_REPO"
mkdir -p runs/bench
stamp="$(date +%Y%m%d-%H%M%S)"
log="runs/bench/$stamp.txt"
# Nodes run with PYTHONOPTIMIZE=1 as in scripts/run_case.sh (skips the generated message
# classes' per-field debug checks); the floor gets the same interpreter setting.
export PYTHONOPTIMIZE=1
if [ "$soak" = 1 ]; then
  log="runs/bench/soak_$stamp.txt"
  nice -n 10 python bench/soak.py "$@" 2>&1 | tee "$log"
  echo "bench.sh: soak results kept in $log"
  exit 0
fi
studies() {  # as a user runs them (no -O); their outputs stay in runs/bench/studies_<stamp>/
  echo "== studies from nothing vs their goals (bench/bench_studies.py)"
  env -u PYTHONOPTIMIZE python bench/bench_studies.py --out "runs/bench/studies_$stamp"
}
if [ "$mode" = studies ]; then
  log="runs/bench/studies_$stamp.txt"
  studies 2>&1 | tee "$log"
  echo "bench.sh: results kept in $log"
  exit 0
fi
{
  echo "== plant core (bench/bench_sim.py --steps $sim_steps)"
  python bench/bench_sim.py --steps "$sim_steps"
  echo; echo "== in-memory closed loop vs its goals (bench/bench_core.py --steps $core_steps)"
  python bench/bench_core.py --steps "$core_steps"
  echo; echo "== controllers (bench/bench_control.py --steps $ctrl_steps)"
  python bench/bench_control.py --steps "$ctrl_steps"
  echo; echo "== a plugin law beside the built-in ones (bench/bench_plugin.py --steps $ctrl_steps)"
  python bench/bench_plugin.py --steps "$ctrl_steps"
  echo; echo "== ROS loop vs DDS ping-pong floor (bench/bench_loop.py --steps $loop_steps)"
  python bench/bench_loop.py --steps "$loop_steps" --repeat 2
  echo; echo "== recorder throughput (bench/bench_recorder.py)"
  python bench/bench_recorder.py --seconds "$rec_seconds"
  echo; echo "== thrust allocation per step, each QP solver (bench/bench_alloc.py --steps $alloc_steps)"
  python bench/bench_alloc.py --steps "$alloc_steps"
  echo; echo "== live view cost (bench/bench_live.py --steps $live_steps --paced-steps $live_paced)"
  python bench/bench_live.py --steps "$live_steps" --paced-steps "$live_paced"
  echo; studies
} 2>&1 | tee "$log"
echo "bench.sh: results kept in $log"
