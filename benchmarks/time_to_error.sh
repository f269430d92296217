#!/usr/bin/env bash
# Seconds from command to error for bad settings (issue 26: under 2 s). Each line: the command, its exit
# status and its wall-clock; PYTHONPATH=<site> times another checkout (see the before/after in docs/reliability.md).
#   bash benchmarks/time_to_error.sh [ROUNDS]
set -u
RUNS=$(mktemp -d)
probes=(
  "locomimic-train iterations=abc"
  "locomimic-train task=NoSuchTask"
  "locomimic-train env.num_envs=0"
  "locomimic-train device=gpu"
  "locomimic-train runs_root=/proc/locomimic"
  "locomimic-train agent=nope"
  "locomimic-train task=Tracking-Flat-G1 +env.rewards.nope.weight=1"
  "locomimic-eval run_dir=$RUNS/none"
  "locomimic-tasks"
)
for round in $(seq "${1:-1}"); do
  for cmd in "${probes[@]}"; do
    t0=$(date +%s.%N)
    (cd "$RUNS" && $cmd > /dev/null 2>&1)  # in an empty folder: runs/ would go there
    t1=$(date +%s.%N)
    printf '%6.2f s  %s\n' "$(echo "$t1 - $t0" | bc)" "$cmd"
  done
done
rm -rf "$RUNS"
