"""The env's memory estimate against what a run really takes: RSS growth per world on the CPU, two sizes.

    python benchmarks/memory_estimate.py Cartpole --sizes 64 512 [--ppo]

For each size a fresh process builds the task's env (after a 1-world env, so imports, kernels and the
model are already paid for), steps it 20 times and, with ``--ppo``, builds the PPO runner and trains one
iteration; the growth of its resident memory (``VmRSS``) from just before the env is its cost. The
difference between the two sizes over the difference in worlds is the per-world cost, beside
``env.bytes_per_world`` (and PPO's :func:`ppo_bytes_per_world`). RSS counts the pages touched, so
buffers that are allocated but never written (spare contact and constraint rows) are not in it: the
estimate, which counts them, should be at or above it.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys


def rss() -> int:
    for line in open("/proc/self/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) * 1024
    raise RuntimeError("no VmRSS in /proc/self/status")


def one(task: str, num_envs: int, ppo: bool) -> dict:
    import torch

    from locomimic.registry import agent_config, get_task, make_runner
    from locomimic.envs import ManagerBasedRlEnv

    spec = get_task(task)
    warm = spec.env_cfg()
    warm.scene.num_envs = 1
    env = ManagerBasedRlEnv(warm, "cpu")
    env.reset()
    for _ in range(3):
        env.step(torch.zeros(1, env.num_actions))
    del env
    cfg = spec.env_cfg()
    cfg.scene.num_envs = num_envs
    before = rss()
    env = ManagerBasedRlEnv(cfg, "cpu")
    env.reset()
    for _ in range(20):
        env.step(torch.zeros(num_envs, env.num_actions))
    out = {"num_envs": num_envs, "env_rss": rss() - before, "env_estimate": env.bytes_per_world}
    if ppo:
        from locomimic.agents.ppo.config import ppo_bytes_per_world

        agent = agent_config("ppo", task)
        runner = make_runner("ppo", env, agent, device="cpu")
        runner.learn(1)
        out.update(total_rss=rss() - before, ppo_estimate=ppo_bytes_per_world(agent, env.observation_dims,
                                                                                  env.num_actions))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("task")
    parser.add_argument("--sizes", type=int, nargs=2, default=(64, 512))
    parser.add_argument("--ppo", action="store_true", help="also build the PPO runner and train one iteration")
    parser.add_argument("--one", type=int, help=argparse.SUPPRESS)  # a child process: one size, JSON out
    args = parser.parse_args()
    if args.one:
        print(json.dumps(one(args.task, args.one, args.ppo)))
        return
    rows = []
    for n in args.sizes:
        cmd = [sys.executable, __file__, args.task, "--one", str(n)] + (["--ppo"] if args.ppo else [])
        rows.append(json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout.splitlines()[-1]))
    small, large = rows
    worlds = large["num_envs"] - small["num_envs"]
    env_rss = (large["env_rss"] - small["env_rss"]) / worlds
    est = large["env_estimate"]
    print(f"{args.task}, {small['num_envs']} -> {large['num_envs']} worlds, per world:")
    print(f"  sim + env:  RSS {env_rss / 1e3:7.1f} kB, estimate {est / 1e3:7.1f} kB ({est / env_rss:.2f}x)")
    if args.ppo:
        total = (large["total_rss"] - small["total_rss"]) / worlds
        both = est + large["ppo_estimate"]
        print(f"  + PPO:      RSS {total / 1e3:7.1f} kB, estimate {both / 1e3:7.1f} kB ({both / total:.2f}x)")


if __name__ == "__main__":
    main()
