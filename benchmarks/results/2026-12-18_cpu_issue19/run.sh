#!/usr/bin/env bash
# Issue 19: CPU figures before (b1f0cc5, parent of the first issue-19 commit f725718) and after (191ff63), interleaved in one run.
export MUJOCO_GL=egl
O=$(cd "$(dirname "$0")" && pwd)
for round in 1 2; do
  for side in before after; do
    if [ $side = before ]; then D=/tmp/before PY=/tmp/vb/bin/python; else D=/work/main PY=/work/main/.venv/bin/python; fi
    cd $D
    $PY -m locomimic.cli.bench env --task Tracking-Flat-G1 --num-envs 64 --steps 20 --repeats 3 --device cpu --json $O/${side}_env_g1_64_r$round.json > $O/${side}_env_g1_r$round.log 2>&1
    $PY -m locomimic.cli.bench env --task PassiveWalker --num-envs 1024 --steps 50 --repeats 3 --device cpu --json $O/${side}_env_walker_1024_r$round.json > $O/${side}_env_walker_r$round.log 2>&1
    $PY -m locomimic.cli.bench ppo --task Tracking-Flat-G1 --num-envs 16 --repeats 3 --device cpu --json $O/${side}_ppo_g1_16_r$round.json > $O/${side}_ppo_g1_r$round.log 2>&1
    [ $round = 1 ] && $PY /work/main/benchmarks/count_kernels.py Tracking-Flat-G1 --num-envs 8 > $O/${side}_count_kernels.log 2>&1
  done
done
echo finished > $O/done
