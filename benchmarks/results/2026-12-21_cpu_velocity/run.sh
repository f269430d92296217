#!/usr/bin/env bash
# Issue 28: Velocity-Rough-G1 on the CPU, 64 worlds: the env with and without its height scan (the same task with
# observations.policy.terms.height_scan=null), interleaved, two rounds; then each observation term timed on its own.
#   source .venv/bin/activate && bash benchmarks/results/2026-12-21_cpu_velocity/run.sh
set -u
O=$(cd "$(dirname "$0")" && pwd)
REPO=$(git -C "$O" rev-parse --show-toplevel)
cd "$REPO"
B="python -m locomimic.cli.bench env --task Velocity-Rough-G1 --num-envs 64 --steps 5 --repeats 3 --device cpu"
for round in 1 2; do
  $B --json $O/rough_64_r$round.json > /dev/null 2>&1
  $B --set observations.policy.terms.height_scan=null --json $O/rough_64_no_scan_r$round.json > /dev/null 2>&1
done
python -m locomimic.cli.bench env --task Velocity-Flat-G1 --num-envs 64 --steps 5 --repeats 3 --device cpu --json $O/flat_64.json > /dev/null 2>&1
for round in 1 2; do  # (round 2 was run on its own, after the rest)
  python benchmarks/term_time.py Velocity-Rough-G1 --num-envs 64 --device cpu --json $O/rough_64_terms_r$round.json > $O/rough_64_terms_r$round.log 2>&1
done
