"""Ours vs mjlab on the same G1 tracking clip, machine and physics settings, in one run.

    python benchmarks/side_by_side.py --mjlab-python /path/to/mjlab/venv/bin/python \
        --clip ../shared/data/motions/lafan1_g1_dance1_subject2.csv --num-envs 16 64 --device cpu

On the GPU machine both stacks share one interpreter and differ by ``PYTHONPATH`` (mjlab's staged
site first, see ``benchmarks/mjlab_gpu_pins.txt``):

    python3 benchmarks/side_by_side.py --mjlab-python python3 --device cuda --num-envs 4096 \
        --mjlab-pythonpath benchmarks/mjlab_shim:/root/mjlab/site:/root/gpu/site --clip dance.csv

Each framework runs in its own process (mjlab pins its own mujoco / mujoco-warp); the runs alternate
(ours, mjlab, ours, mjlab, ...) so drift on a shared machine hits both alike. Prints the table and
the ratio of medians, and writes JSON with ``--json``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _ours(npz: Path, num_envs: int, device: str, steps: int, repeats: int, sets: list[str]) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "ours.json"
        cmd = [sys.executable, "-m", "locomimic.cli.bench", "env", "--task", "Tracking-Flat-G1",
               "--num-envs", str(num_envs), "--device", device, "--steps", str(steps), "--repeats", str(repeats),
               "--set", f"motion_file={npz}", "--json", str(out)] + [a for kv in sets for a in ("--set", kv)]
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        return json.loads(out.read_text())


def _mjlab_env(device: str, pythonpath: str | None) -> dict:
    # mjlab defaults MUJOCO_GL to egl, and mujoco's import then fails where no EGL library is installed
    # (the GPU machine); the benchmark never renders.
    env = dict(os.environ, WANDB_MODE="disabled", MUJOCO_GL="disable")
    if device == "cpu":
        env["CUDA_VISIBLE_DEVICES"] = ""
    if pythonpath is not None:
        env["PYTHONPATH"] = pythonpath
    return env


def _mjlab(python: str, npz: Path, num_envs: int, device: str, steps: int, repeats: int, pythonpath: str | None) -> dict:
    cmd = [python, str(HERE / "mjlab_env_bench.py"), "--motion", str(npz), "--num-envs", str(num_envs),
           "--device", device, "--steps", str(steps), "--repeats", str(repeats)]
    out = subprocess.run(cmd, capture_output=True, text=True, env=_mjlab_env(device, pythonpath))
    if out.returncode != 0:
        sys.exit(f"mjlab's benchmark failed ({' '.join(cmd)}):\n{out.stderr[-4000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--mjlab-python", required=True)
    p.add_argument("--mjlab-pythonpath", default=None, help="PYTHONPATH for mjlab's processes (default: inherited)")
    p.add_argument("--clip", type=Path, default=HERE.parent.parent / "shared/data/motions/lafan1_g1_dance1_subject2.csv")
    p.add_argument("--num-envs", type=int, nargs="+", default=[16, 64])
    p.add_argument("--device", default="cpu")
    p.add_argument("--steps", type=int, default=30)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--rounds", type=int, default=2, help="alternating rounds per framework")
    p.add_argument("--json", type=Path, default=None)
    p.add_argument("--ours-set", action="append", default=[], metavar="KEY=VALUE",
                   help="env config override for our env, e.g. capture_step=true (repeatable)")
    args = p.parse_args()

    from locomimic.motions import convert_csv

    work = Path(tempfile.mkdtemp(prefix="side_by_side_"))
    ours_npz = work / "ours.npz"
    convert_csv(args.clip, ours_npz, input_fps=30, output_fps=50)
    convert = [args.mjlab_python, "-m", "mjlab.scripts.csv_to_npz", "--input-file", str(args.clip.resolve()),
               "--output-name", "bench", "--input-fps", "30", "--output-fps", "50", "--device",
               "cpu" if args.device == "cpu" else "cuda:0"]
    out = subprocess.run(convert, capture_output=True, text=True, env=_mjlab_env(args.device, args.mjlab_pythonpath), cwd=work)
    if out.returncode != 0:
        sys.exit(f"mjlab's converter failed ({' '.join(convert)}):\n{out.stderr[-4000:]}")
    mjlab_npz = work / "mjlab.npz"
    shutil.copy("/tmp/motion.npz", mjlab_npz)

    rows = []
    for n in args.num_envs:
        ours, theirs = [], []
        for _ in range(args.rounds):
            ours.append(_ours(ours_npz, n, args.device, args.steps, args.repeats, args.ours_set))
            theirs.append(_mjlab(args.mjlab_python, mjlab_npz, n, args.device, args.steps, args.repeats,
                                 args.mjlab_pythonpath))
        o = statistics.median(r["env_steps_per_s"]["median"] for r in ours)
        t = statistics.median(r["env_steps_per_s"]["median"] for r in theirs)
        rows.append({
            "num_envs": n, "ours_env_steps_per_s": o, "mjlab_env_steps_per_s": t, "ratio": o / t,
            "ours_outside_physics": statistics.median(r["outside_physics_share"] for r in ours),
            "mjlab_outside_physics": statistics.median(r["outside_physics_share"] for r in theirs),
            "ours_runs": ours, "mjlab_runs": theirs,
        })
    card = rows[0]["ours_runs"][0]["card"]
    print(f"G1 tracking env, random actions, {args.device} ({card}), clip {args.clip.name}")
    print(f"{'envs':>6} {'ours steps/s':>14} {'mjlab steps/s':>14} {'ratio':>7} {'ours non-phys':>14} {'mjlab non-phys':>15}")
    for r in rows:
        print(f"{r['num_envs']:>6} {r['ours_env_steps_per_s']:>14,.0f} {r['mjlab_env_steps_per_s']:>14,.0f} "
              f"{r['ratio']:>7.2f} {r['ours_outside_physics']:>14.0%} {r['mjlab_outside_physics']:>15.0%}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
