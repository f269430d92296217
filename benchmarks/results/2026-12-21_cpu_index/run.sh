#!/usr/bin/env bash
# Before (BASE: a worktree of the parent commit with its own venv) and after (this worktree), interleaved A B A B.
# Usage: BASE=/work/wt-index-base bash benchmarks/results/2026-12-21_cpu_index/run.sh
set -u
here=$(cd "$(dirname "$0")" && pwd); repo=$(cd "$here/../../.." && pwd); base=${BASE:?set BASE}
export OMP_NUM_THREADS=1
for round in ${ROUNDS:-1 2}; do
  for side in before after; do
    root=$repo; [ $side = before ] && root=$base
    for task in Tracking-Flat-G1 Velocity-Flat-G1; do
      "$root/.venv/bin/locomimic-bench" env --task $task --num-envs 64 --device cpu --steps 20 --repeats 3 \
        --json "$here/${task}_${side}_r${round}.json" > "$here/${task}_${side}_r${round}.log" 2>&1
      "$root/.venv/bin/python" "$repo/benchmarks/step_profile.py" $task --num-envs 64 --managers-only --steps 30 \
        2>/dev/null | tail -1 | sed "s/^/$side r$round: /" | tee -a "$here/managers_only.txt"
    done
  done
done
