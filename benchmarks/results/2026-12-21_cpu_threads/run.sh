#!/usr/bin/env bash
# The torch_threads default (issue 27): PPO iterations of Cartpole, the walker and G1 tracking on the CPU with
# 1 / 2 / all threads, on this machine as it is and with one busy-loop process per core but one ("loaded").
#   [ROUNDS=2] bash benchmarks/results/2026-12-21_cpu_threads/run.sh LABEL [loaded]
# writes <LABEL>_<task>_<threads>.json beside this script (locomimic-bench ppo --json).
set -u
cd "$(dirname "$0")"
LABEL=${1:?label}; LOAD=${2:-}
pids=()
if [ "$LOAD" = loaded ]; then  # one core kept busy, as another user's job would
  python3 -c "while True: pass" & pids+=($!)
fi
for round in $(seq "${ROUNDS:-2}"); do
  for threads in 1 2 all; do
    locomimic-bench ppo --task Cartpole --num-envs 64 --repeats 3 --device cpu --torch-threads $threads \
        --json ${LABEL}_cartpole_${threads}_r$round.json > /dev/null 2>&1
    locomimic-bench ppo --task PassiveWalker --num-envs 64 --repeats 3 --device cpu --torch-threads $threads \
        --json ${LABEL}_walker_${threads}_r$round.json > /dev/null 2>&1
    locomimic-bench ppo --task Tracking-Flat-G1 --num-envs 16 --repeats 2 --device cpu --torch-threads $threads \
        --json ${LABEL}_g1_${threads}_r$round.json > /dev/null 2>&1
  done
done
[ ${#pids[@]} -gt 0 ] && kill "${pids[@]}"
uptime
