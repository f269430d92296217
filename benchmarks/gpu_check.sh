#!/usr/bin/env bash
# On the GPU machine, after the stack is staged into /root/gpu/site: install locomimic, run the GPU-marked
# tests and the throughput benchmarks; results land in $OUT (or ./gpu_out).
set -u
OUT=${OUT:-gpu_out}; mkdir -p "$OUT"
export PYTHONPATH=/root/gpu/site PYTHONUNBUFFERED=1 WANDB_MODE=offline
python3 -m pip install -q --no-deps --target /root/gpu/site .gpu/extra/*.whl 2>/dev/null
python3 -m pip install -q --no-deps --no-build-isolation -e . > "$OUT/install.log" 2>&1 || { cat "$OUT/install.log"; exit 1; }
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$OUT/card.txt"
timeout 240 python3 -m pytest -q -m gpu tests/ -p no:cacheprovider 2>&1 | tail -15 | tee "$OUT/gpu_tests.txt"
for n in 4096 16384; do
  timeout 120 python3 -m locomimic.cli.bench sim --task Cartpole --num-envs $n --steps 200 --json "$OUT/sim_cartpole_$n.json" 2>&1 | grep -v "^Module\|^Warp"
done
timeout 200 python3 -m locomimic.cli.bench sim --task Tracking-Flat-G1 --num-envs 4096 --steps 100 --json "$OUT/sim_g1_4096.json" 2>&1 | grep -v "^Module\|^Warp"
timeout 200 python3 -m locomimic.cli.bench env --task Tracking-Flat-G1 --num-envs 4096 --steps 100 --json "$OUT/env_g1_4096.json" 2>&1 | grep -v "^Module\|^Warp"
if python3 -c "import locomimic; locomimic.get_task('PassiveWalker')" 2>/dev/null; then
  timeout 200 python3 -m locomimic.cli.bench env --task PassiveWalker --num-envs 65536 --steps 100 --json "$OUT/env_walker_65536.json" 2>&1 | grep -v "^Module\|^Warp"
fi
