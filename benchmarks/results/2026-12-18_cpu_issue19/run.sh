#!/usr/bin/env bash
# Issue 19: CPU figures before (b1f0cc5, the parent of the first issue-19 commit f725718) and after
# (191ff63), interleaved in one run, two rounds. Each side is a git worktree in its own venv, which
# takes every dependency from the active venv (a .pth line) and only its own editable locomimic.
#   source .venv/bin/activate && bash benchmarks/results/2026-12-18_cpu_issue19/run.sh
set -u
export MUJOCO_GL=egl
O=$(cd "$(dirname "$0")" && pwd)
REPO=$(git -C "$O" rev-parse --show-toplevel)
SITE=$(python -c "import sysconfig; print(sysconfig.get_paths()['purelib'])")
W=${WORK:-/tmp/issue19_bench}
declare -A REV=([before]=${BEFORE:-b1f0cc5} [after]=${AFTER:-191ff63})
for side in before after; do
  [ -d "$W/$side" ] || git -C "$REPO" worktree add -f "$W/$side" "${REV[$side]}" -q
  if [ ! -x "$W/venv_$side/bin/python" ]; then
    python -m venv "$W/venv_$side"
    echo "$SITE" > "$("$W/venv_$side/bin/python" -c "import sysconfig; print(sysconfig.get_paths()['purelib'])")/base.pth"
    (cd /tmp && "$W/venv_$side/bin/python" -m pip install -q --no-deps -e "$W/$side")
  fi
done
for round in 1 2; do
  for side in before after; do
    D=$W/$side PY=$W/venv_$side/bin/python
    cd "$D"
    $PY -m locomimic.cli.bench env --task Tracking-Flat-G1 --num-envs 64 --steps 20 --repeats 3 --device cpu --json $O/${side}_env_g1_64_r$round.json > /dev/null 2>&1
    $PY -m locomimic.cli.bench env --task PassiveWalker --num-envs 1024 --steps 50 --repeats 3 --device cpu --json $O/${side}_env_walker_1024_r$round.json > /dev/null 2>&1
    $PY -m locomimic.cli.bench ppo --task Tracking-Flat-G1 --num-envs 16 --repeats 3 --device cpu --json $O/${side}_ppo_g1_16_r$round.json > /dev/null 2>&1
    # the current count_kernels.py on both sides (the older one did not count the simulation passes)
    [ $round = 1 ] && $PY "$REPO/benchmarks/count_kernels.py" Tracking-Flat-G1 --num-envs 8 > $O/${side}_count_kernels.log 2>&1
  done
done
