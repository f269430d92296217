#!/usr/bin/env bash
# The GPU acceptance runs, one phase per device call (each ends inside the 10-minute limit of a call).
# After staging (../shared/hooks/gpu/stage, and the mjlab stack with
# GPU_NAME=mjlab GPU_PINS=benchmarks/mjlab_gpu_pins.txt) and copying the chunks to /root/gpu and
# /root/mjlab (one device call per chunk), on the GPU machine:
#
#   bash benchmarks/gpu_session.sh install     # locomimic (and pytest) into the staged site; the card
#   bash benchmarks/gpu_session.sh bench       # mjlab side by side, env/sim/ppo/sac/tdmpc2 benches, GPU tests
#   bash benchmarks/gpu_session.sh tracking    # PPO on G1 tracking (CLIP_NAME=walk|dance), resumable across calls, then eval
#   bash benchmarks/gpu_session.sh offpolicy   # SAC and MeanSAC (same budget), TD-MPC2, walker pipeline
#   bash benchmarks/gpu_session.sh myo_bench   # MyoFullBody tracking: sim / env at 1024, 4096, 8192 worlds, PPO iteration
#   bash benchmarks/gpu_session.sh myo_train   # PPO on MyoFullBody tracking (8192 envs, TRAIN_MIN), then eval
#
# Each phase writes <phase>.log and <phase>.tar (JSON, metrics, eval results) into $OUT (default gpu_out).
# CLIP is the LAFAN1 dance clip (CSV) for the side-by-side run; TRAIN_MIN the tracking run's minutes;
# CAPTURE=true / false forces the recorded step on or off (default: on where the step-graph tests passed).
set -u
PHASE=${1:?phase: install | bench | tracking | offpolicy | myo_bench | myo_train}
OUT=${OUT:-gpu_out}; mkdir -p "$OUT"; OUT=$(cd "$OUT" && pwd)
CLIP=${CLIP:-/root/gpu/data/dance.csv}
RUNS=${RUNS:-/root/runs}
RES=/root/results/$PHASE; mkdir -p "$RES" "$RUNS"
CARD=$(nvidia-smi --query-gpu=name --format=csv,noheader 2>/dev/null | head -1); echo "$CARD" > "$RES/card.txt"
export PYTHONPATH=/root/gpu/site PYTHONUNBUFFERED=1 WANDB_MODE=offline
LOG="$OUT/$PHASE.log"
exec > >(tee -a "$LOG") 2>&1
quiet() { grep -v "^Module \|^Warp \|^Warp CUDA\|limit reached - please increase\|To disable the print warning" || true; }
save() { tar cf "$OUT/$PHASE.tar" -C "$RES" . 2>/dev/null; }  # after every step: a killed call keeps what ran
step() { save; echo; echo "=== $* ($(date +%T))"; }
bench() { local t=$1; shift; timeout "$t" python3 -m locomimic.cli.bench "$@" 2>&1 | quiet; }
finish() { save; echo "=== done $PHASE ($(date +%T))"; }
# The recorded step (capture_step) where the bench phase's step-graph tests passed on this machine,
# else op by op; CAPTURE=true / false overrides.
cap() { if [ "${CAPTURE:-auto}" != auto ]; then echo "$CAPTURE"; elif [ -f /root/step_graph_ok ]; then echo true; else echo false; fi; }

case "$PHASE" in
install)
  # Our stack: benchmarks/gpu_stage.sh's chunks (one xz tar of a ready site folder and the dance clip),
  # copied to /root/gpu one device call each. mjlab's: ../shared/hooks/gpu/stage's wheel chunks in
  # /root/mjlab (pip rejects the staged warp-lang wheel's rewritten RECORD, so warp is unzipped).
  t0=$(date +%s)
  if [ ! -f /root/gpu/site/.done ]; then
    (cd /root/gpu && cat chunk.* | xz -dc | tar xf - && echo "unpacked /root/gpu/site in $(( $(date +%s) - t0 )) s")
  fi
  if [ -d /root/mjlab ] && [ ! -f /root/mjlab/site/.done ]; then
    (cd /root/mjlab && cat chunk.* | tar xf - \
      && python3 -m pip install -q --no-index --no-deps --no-compile --upgrade --target site \
           $(ls wheels/*.whl | grep -v warp_lang) \
      && python3 -c "import glob, zipfile; [zipfile.ZipFile(w).extractall('site') for w in glob.glob('wheels/warp_lang-*.whl')]" \
      && touch site/.done && echo "unstaged /root/mjlab/site")
    # Wheels mjlab needs beyond its pins (typeguard, asked for by tyro when it parses the converter's CLI).
    ls .mjlab/extra/*.whl >/dev/null 2>&1 && python3 -m pip install -q --no-deps --upgrade --target /root/mjlab/site .mjlab/extra/*.whl 2>&1 | tail -2
  fi
  python3 -m pip install -q --no-deps --no-build-isolation -e . 2>&1 | tail -3
  nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader
  python3 -c "import locomimic, mujoco, mujoco_warp, warp, torch; print('locomimic ok | torch', torch.__version__, '| mujoco', mujoco.__version__, '| warp', warp.__version__)"
  echo "install took $(( $(date +%s) - t0 )) s"
  ;;
bench)  # BENCH_ITEMS picks and orders the items (default: all)
  for item in ${BENCH_ITEMS:-side_by_side tests walker tdmpc2 g1 cartpole}; do
    case $item in
    side_by_side)
      step "ours vs mjlab, G1 tracking, dance clip, 4096 envs"
      timeout 300 python3 benchmarks/side_by_side.py --mjlab-python python3 --device cuda --num-envs 4096 \
          --mjlab-pythonpath "$PWD/benchmarks/mjlab_shim:/root/mjlab/site:/root/gpu/site" --clip "$CLIP" \
          --steps 50 --repeats 3 --rounds ${ROUNDS:-2} --ours-set capture_step=$(cap) \
          --json "$RES/side_by_side_4096.json" 2>&1 | quiet ;;
    g1env)
      step "G1 tracking env, 4096 envs: op-by-op step (compiles the kernels on a bare machine), recorded step, physics alone"
      bench 180 env --task Tracking-Flat-G1 --num-envs 4096 --steps 50 --repeats 3 --set capture_step=false \
          --json "$RES/env_g1_4096_eager.json"
      bench 90 env --task Tracking-Flat-G1 --num-envs 4096 --steps 50 --repeats 3 --set capture_step=true \
          --json "$RES/env_g1_4096_graph.json"
      bench 60 sim --task Tracking-Flat-G1 --num-envs 4096 --steps 50 --json "$RES/sim_g1_4096.json" ;;
    ppo)
      step "G1 tracking: PPO iteration, 4096 envs"
      bench 90 ppo --task Tracking-Flat-G1 --num-envs 4096 --repeats 3 --set capture_step=$(cap) \
          --json "$RES/ppo_g1_4096.json" ;;
    tests)
      step "GPU-marked tests"
      # a bare machine compiles every kernel the tests touch first: give them the time (TESTS_S)
      timeout ${TESTS_S:-420} python3 -m pytest -q -rA -m gpu tests/ -p no:cacheprovider --durations=0 > "$RES/tests.log" 2>&1
      grep "^PASSED\|^FAILED\|^ERROR\|passed\|failed\|skipped" "$RES/tests.log" | tail -15
      if grep -q "^PASSED tests/test_step_graph.py" "$RES/tests.log" \
          && ! grep -q "^FAILED tests/test_step_graph.py\|^ERROR tests/test_step_graph.py" "$RES/tests.log"; then
        touch /root/step_graph_ok
      fi
      echo "recorded step for the runs that follow: capture_step=$(cap)" ;;
    walker)
      step "passive walker env"
      for n in ${WALKER_ENVS:-262144 65536}; do  # the first run also compiles the walker's kernels
        bench 120 env --task PassiveWalker --num-envs $n --steps 50 --repeats 3 --json "$RES/env_walker_$n.json"
      done ;;
    tdmpc2)
      step "TD-MPC2 planning latency and updates, 512 envs"
      bench 100 tdmpc2 --task Tracking-Flat-G1 --num-envs 512 --steps 4 --repeats 3 --json "$RES/tdmpc2_g1_512.json"
      bench 100 tdmpc2 --task Tracking-Flat-G1 --num-envs 512 --steps 4 --repeats 3 --agent-set planning_dtype=bfloat16 \
          --json "$RES/tdmpc2_g1_512_bf16.json" ;;
    g1)
      step "G1 tracking: physics, env, PPO iteration, SAC / MeanSAC updates"
      bench 60 sim --task Tracking-Flat-G1 --num-envs 4096 --steps 50 --json "$RES/sim_g1_4096.json"
      bench 60 env --task Tracking-Flat-G1 --num-envs 4096 --steps 50 --json "$RES/env_g1_4096.json"
      bench 90 ppo --task Tracking-Flat-G1 --num-envs 4096 --repeats 3 --json "$RES/ppo_g1_4096.json"
      bench 60 sac --task Tracking-Flat-G1 --num-envs 4096 --steps 20 --repeats 3 --json "$RES/sac_g1_4096.json"
      bench 60 sac --agent meansac --task Tracking-Flat-G1 --num-envs 4096 --steps 20 --repeats 3 \
          --json "$RES/meansac_g1_4096.json" ;;
    cartpole)
      step "Cartpole physics"
      for n in 4096 16384; do bench 40 sim --task Cartpole --num-envs $n --steps 200 --json "$RES/sim_cartpole_$n.json"; done ;;
    esac
  done
  finish
  ;;
tracking)
  # PPO on G1 tracking that spans device calls: CLIP_NAME=walk (the embedded clip) or dance. A run kept
  # in the repository (benchmarks/results/ppo_<clip>/run/<run folder>, written by
  # `python benchmarks/gpu_campaign.py absorb`) is resumed under its own name, iterations and clock;
  # else a new one starts. Every 30 s the run folder's latest checkpoint, configs, metrics and events
  # are packed into $OUT/run_ppo_<clip>.tar, so a machine taken back mid-call loses 30 s, not the run.
  name=ppo_${CLIP_NAME:-walk} N=${NUM_ENVS:-4096}
  motion=()
  if [ "${CLIP_NAME:-walk}" = dance ]; then
    npz=/root/gpu/data/dance.npz
    [ -f $npz ] || python3 -m locomimic.cli.motion convert "$CLIP" -o $npz 2>&1 | quiet
    motion=(+env.motion_file=$npz)
  fi
  kept=$(ls -d benchmarks/results/$name/run/*/ 2>/dev/null | head -1)
  if [ -n "$kept" ]; then
    run=$RUNS/Tracking-Flat-G1/ppo/$(basename "$kept"); mkdir -p "$(dirname "$run")"; rm -rf "$run"
    cp -r "$kept" "$run"
    args=(resume=true run_dir="$run")
  elif [ -f "$RUNS/.last_$name" ] && [ -d "$(cat "$RUNS/.last_$name")" ]; then  # an earlier call on this machine
    run=$(cat "$RUNS/.last_$name")
    args=(resume=true run_dir="$run")
  else
    args=(task=Tracking-Flat-G1 env.num_envs=$N "${motion[@]}")
  fi
  pack() {  # the newest run folder, its latest checkpoint only
    local r=${run:-$(ls -d $RUNS/Tracking-Flat-G1/ppo/*/ 2>/dev/null | tail -1)}; r=${r%/}
    [ -n "$r" ] && [ -d "$r" ] || return 0
    local ck=$(cd "$r" && ls model_*.pt 2>/dev/null | sort -t_ -k2 -n | tail -1)
    echo "$CARD" > "$r/card.txt"
    local files=$(cd "$r" && ls card.txt *.yaml metrics.jsonl events.out.tfevents* policy.onnx eval.json 2>/dev/null)
    (cd "$(dirname "$r")" && tar cf "$OUT/.run_$name.tar" $(for f in $files $ck; do echo "$(basename "$r")/$f"; done)) \
      && mv "$OUT/.run_$name.tar" "$OUT/run_$name.tar"
  }
  step "PPO, Tracking-Flat-G1, ${CLIP_NAME:-walk} clip, $N envs, ${TRAIN_MIN:-7} min, ${args[*]}"
  (while sleep 30; do pack; done) & packer=$!
  timeout ${TRAIN_TIMEOUT:-520} python3 -m locomimic.cli.train iterations=100000 time_limit_min=${TRAIN_MIN:-7} \
      runs_root=$RUNS logger=tensorboard agent.save_interval=${SAVE_EVERY:-50} +env.capture_step=$(cap) "${args[@]}" 2>&1 | quiet
  kill $packer 2>/dev/null
  run=${run:-$(ls -d $RUNS/Tracking-Flat-G1/ppo/*/ | tail -1)}; run=${run%/}
  echo "$run" > "$RUNS/.last_$name"
  pack
  step "locomimic-eval $run"
  timeout ${EVAL_TIMEOUT:-90} python3 -m locomimic.cli.eval run_dir="$run" num_envs=${EVAL_ENVS:-1024} \
      output="$run/eval.json" 2>&1 | quiet
  pack
  finish
  ;;
offpolicy)
  # Seven runs share the card, so their wall-clock says nothing; their curves (per env step) do.
  step "SAC, MeanSAC, PPO on the walk and dance clips (4096 envs), TD-MPC2 on G1 and the walker (512), walker pipeline: concurrently"
  M=${TRAIN_MIN:-5.5} N=${NUM_ENVS:-4096} NT=${TD_ENVS:-512} NE=${EVAL_ENVS:-1024}
  pids=()  # waited for by pid: a bare `wait` would also wait for the log's tee, which never ends
  train() {  # train LOG OVERRIDES...: one run in the background, its output in $RES/LOG.log
    local log=$1; shift
    timeout 480 python3 -m locomimic.cli.train time_limit_min=$M +env.capture_step=$(cap) "$@" \
        > "$RES/$log.log" 2>&1 &
    pids+=($!)
  }
  evaluate() {  # evaluate NAME RUN_DIR [NUM_ENVS]: locomimic-eval in the background, JSON to $RES/eval_NAME.json
    timeout 120 python3 -m locomimic.cli.eval run_dir="$2" num_envs=${3:-$NE} output="$RES/eval_$1.json" \
        > "$RES/eval_$1.log" 2>&1 &
    pids+=($!)
  }
  keep() {  # keep NAME RUN_DIR: the run's configs and logs (not its checkpoints) in $RES/runs/NAME
    mkdir -p "$RES/runs/$1" && find "$2" -maxdepth 1 \( -name "*.yaml" -o -name "metrics.jsonl" \
        -o -name "events.out.tfevents*" \) -exec cp {} "$RES/runs/$1/" \;
  }
  G1="task=Tracking-Flat-G1 env.num_envs=$N"
  for a in sac meansac; do
    train train_$a $G1 agent=$a iterations=${SAC_ITS:-4000} runs_root=$RUNS logger=none
  done
  train train_tdmpc2 task=Tracking-Flat-G1 agent=tdmpc2 env.num_envs=$NT agent.explore_envs=$((NT / 4)) iterations=100000 runs_root=$RUNS logger=none
  train train_ppo_walk $G1 iterations=100000 runs_root=$RUNS/walk logger=tensorboard
  train train_ppo_dance $G1 iterations=100000 +env.motion_file="$PWD/${DANCE:-.gpu/dance/dance.npz}" \
      runs_root=$RUNS/dance logger=tensorboard
  train train_tdmpc2_walker task=PassiveWalker agent=tdmpc2 env.num_envs=$NT agent.explore_envs=$((NT / 4)) iterations=100000 runs_root=$RUNS logger=none
  timeout 480 python3 -m locomimic.cli.pipeline passive_walker --set device=${PIPELINE_DEVICE:-cuda} --set video=false \
      --set runs_root=$RUNS > "$RES/walker_pipeline.log" 2>&1 &
  pids+=($!)
  wait "${pids[@]}"; pids=()
  step "locomimic-eval of every run (concurrently)"
  for a in sac meansac tdmpc2; do
    run=$(ls -d $RUNS/Tracking-Flat-G1/$a/* 2>/dev/null | tail -1)
    [ -n "$run" ] || { echo "no $a run"; continue; }
    keep $a "$run"
    evaluate $a "$run" $([ $a = tdmpc2 ] && echo ${TD_EVAL_ENVS:-32})  # MPPI plans each step: fewer envs
  done
  run=$(ls -d $RUNS/PassiveWalker/tdmpc2/* 2>/dev/null | tail -1)
  [ -n "$run" ] && keep tdmpc2_walker "$run"
  for clip in walk dance; do
    run=$(ls -d $RUNS/$clip/Tracking-Flat-G1/ppo/* 2>/dev/null | tail -1)
    [ -n "$run" ] || { echo "no ppo $clip run"; continue; }
    keep ppo_$clip "$run"
    evaluate ppo_$clip "$run"
  done
  wait "${pids[@]}"
  for log in "$RES"/train_*.log "$RES"/eval_*.log; do
    echo "--- $(basename "$log")"; grep -v "^Module \|^Warp " "$log" | tail -6
  done
  tail -25 "$RES/walker_pipeline.log"
  w=$(ls -d $RUNS/PassiveWalker/pipeline/* 2>/dev/null | tail -1)
  [ -n "$w" ] && find "$w" -maxdepth 1 \( -name "*.json" -o -name "*.md" -o -name "*.csv" \) -exec cp {} "$RES"/ \;
  finish
  ;;
myo_bench)
  # The musculoskeletal task (docs/musculoskeletal.md); its first run compiles the model's kernels.
  MYO=Tracking-Flat-MyoFullBody
  step "MyoFullBody: physics and env, ${MYO_ENVS:-1024 4096 8192} worlds"
  for n in ${MYO_ENVS:-1024 4096 8192}; do
    bench 180 sim --task $MYO --num-envs $n --steps 20 --repeats 3 --json "$RES/sim_myo_$n.json"
    bench 150 env --task $MYO --num-envs $n --steps 20 --repeats 3 --set capture_step=$(cap) --json "$RES/env_myo_$n.json"
  done
  step "MyoFullBody: PPO iteration (Table 13: 8192 envs x 80 steps, 128 mini-batches, 5 x 1024 LayerNorm MLPs)"
  bench 200 ppo --task $MYO --num-envs 8192 --repeats 2 --set capture_step=$(cap) --json "$RES/ppo_myo_8192.json"
  finish
  ;;
myo_train)
  # One call's worth of PPO towards the report's Table 4 (its 1 B steps take hours at any rate measured here);
  # the run's configs and metrics, and the eval of its last checkpoint, come back.
  MYO=Tracking-Flat-MyoFullBody
  step "PPO, $MYO, ${NUM_ENVS:-8192} envs, ${TRAIN_MIN:-7} min"
  timeout ${TRAIN_TIMEOUT:-520} python3 -m locomimic.cli.train task=$MYO env.num_envs=${NUM_ENVS:-8192} iterations=100000 \
      time_limit_min=${TRAIN_MIN:-7} runs_root=$RUNS logger=none +env.capture_step=$(cap) 2>&1 | quiet
  run=$(ls -d $RUNS/$MYO/ppo/*/ 2>/dev/null | tail -1); run=${run%/}
  if [ -n "$run" ]; then
    mkdir -p "$RES/run" && find "$run" -maxdepth 1 \( -name "*.yaml" -o -name "metrics.jsonl" \) -exec cp {} "$RES/run/" \;
    step "locomimic-eval $run"
    timeout ${EVAL_TIMEOUT:-60} python3 -m locomimic.cli.eval run_dir="$run" num_envs=${EVAL_ENVS:-1024} \
        output="$RES/eval_myo.json" 2>&1 | quiet
  fi
  finish
  ;;
*) echo "unknown phase $PHASE"; exit 2 ;;
esac
