"""Env steps/s of mjlab's G1 tracking env (run with mjlab's own Python; prints one JSON line).

    MJLAB_PYTHON benchmarks/mjlab_env_bench.py --motion motion.npz --num-envs 64 --device cpu
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import torch


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--motion", required=True)
    p.add_argument("--num-envs", type=int, default=64)
    p.add_argument("--device", default="cpu")
    p.add_argument("--steps", type=int, default=50)
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args()

    import mjlab.tasks  # noqa: F401  (registers the tasks)
    from mjlab.envs import ManagerBasedRlEnv
    from mjlab.tasks.registry import load_env_cfg

    cfg = load_env_cfg("Mjlab-Tracking-Flat-Unitree-G1")
    cfg.commands["motion"].motion_file = args.motion
    cfg.scene.num_envs = args.num_envs
    env = ManagerBasedRlEnv(cfg=cfg, device=args.device)
    env.reset()
    dim = sum(env.action_manager.action_term_dim)
    action = torch.zeros(args.num_envs, dim, device=args.device)

    def sync():
        if args.device.startswith("cuda"):
            torch.cuda.synchronize()

    for _ in range(5):
        env.step(action.normal_(0.0, 0.5))
    rates, phys = [], []
    for _ in range(args.repeats):
        sync()
        t = time.perf_counter()
        for _ in range(args.steps):
            env.step(action.normal_(0.0, 0.5))
        sync()
        rates.append(args.num_envs * args.steps / (time.perf_counter() - t))
        sync()
        t = time.perf_counter()
        for _ in range(args.steps):
            for _ in range(cfg.decimation):
                env.sim.step()
        sync()
        phys.append(args.num_envs * args.steps / (time.perf_counter() - t))
    med, pmed = statistics.median(rates), statistics.median(phys)
    print(json.dumps({
        "framework": "mjlab", "num_envs": args.num_envs, "device": args.device,
        "env_steps_per_s": {"median": med, "min": min(rates), "max": max(rates)},
        "physics_only_env_steps_per_s": {"median": pmed, "min": min(phys), "max": max(phys)},
        "outside_physics_share": max(0.0, 1.0 - med / pmed),
        "sim": {"timestep": cfg.sim.mujoco.timestep, "iterations": cfg.sim.mujoco.iterations,
                "ls_iterations": cfg.sim.mujoco.ls_iterations, "nconmax": cfg.sim.nconmax, "njmax": cfg.sim.njmax,
                "decimation": cfg.decimation},
    }))


if __name__ == "__main__":
    main()
