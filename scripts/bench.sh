#!/usr/bin/env bash
# Benchmarks (never run by the tests): core plant cost, the in-memory closed loop against its
# goals, controller cost, the ROS loop (one process per node and composed) against the bare
# DDS ping-pong floor, recorder throughput, thrust allocation per QP solver. Every comparison
# is measured side by side in this one run. Output: a table per benchmark and a
# 'BENCH_JSON {...}' line each; all of it is also written to runs/bench/<timestamp>.txt.
#   scripts/bench.sh [--quick] [--full] [--soak [bench/soak.py options]]
#     --quick  fewer steps (about 3 min); --full  a full 87,000-step case 1 through ROS
#     --soak   only the soak, niced: case 2 repeated to 24 h simulated through ROS, recorded,
#              the redundant pair (bench/soak.py --hours H --single ...; hours of wall time)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
sim_steps=87000; core_steps=3000; ctrl_steps=3000; loop_steps=10000; rec_seconds=10; alloc_steps=3000
soak=0
if [ "${1:-}" = "--soak" ]; then soak=1; shift; fi
if [ "$soak" = 0 ] && [ "$#" -gt 1 ]; then
  echo "bench.sh: one option at most, got '$*' (use --quick or --full)" >&2; exit 2
fi
[ "$soak" = 1 ] || case "${1:-}" in
  --quick) sim_steps=20000; core_steps=1000; ctrl_steps=1000; loop_steps=3000; rec_seconds=5; alloc_steps=500;;
  --full) loop_steps=87000;;
  -h|--help) awk 'NR > 1 && /^#/ {sub(/^# ?/, ""); print; next} NR > 1 {exit}' "$0"; exit 0;;
  "") ;;
  *) echo "bench.sh: unknown option '$1' (use --quick or --full)" >&2; exit 2;;
esac
DPS_SETUP_QUIET=1 "$here/setup.sh"
# shellcheck disable=SC1091
. "$here/env.sh"
cd "$DPS_REPO"
mkdir -p runs/bench
log="runs/bench/$(date +%Y%m%d-%H%M%S).txt"
# Nodes run with PYTHONOPTIMIZE=1 as in scripts/run_case.sh (skips the generated message
# classes' per-field debug checks); the floor gets the same interpreter setting.
export PYTHONOPTIMIZE=1
if [ "$soak" = 1 ]; then
  log="runs/bench/soak_$(date +%Y%m%d-%H%M%S).txt"
  nice -n 10 python bench/soak.py "$@" 2>&1 | tee "$log"
  echo "bench.sh: soak results kept in $log"
  exit 0
fi
{
  echo "== plant core (bench/bench_sim.py --steps $sim_steps)"
  python bench/bench_sim.py --steps "$sim_steps"
  echo; echo "== in-memory closed loop vs its goals (bench/bench_core.py --steps $core_steps)"
  python bench/bench_core.py --steps "$core_steps"
  echo; echo "== controllers (bench/bench_control.py --steps $ctrl_steps)"
  python bench/bench_control.py --steps "$ctrl_steps"
  echo; echo "== ROS loop vs DDS ping-pong floor (bench/bench_loop.py --steps $loop_steps)"
  python bench/bench_loop.py --steps "$loop_steps" --repeat 2
  echo; echo "== recorder throughput (bench/bench_recorder.py)"
  python bench/bench_recorder.py --seconds "$rec_seconds"
  echo; echo "== thrust allocation per step, each QP solver (bench/bench_alloc.py --steps $alloc_steps)"
  python bench/bench_alloc.py --steps "$alloc_steps"
} 2>&1 | tee "$log"
echo "bench.sh: results kept in $log"
