"""Seconds per call of each observation term of a task's env, beside the env step: the share of the step each takes.

    python benchmarks/term_time.py Velocity-Rough-G1 --num-envs 64 --device cpu [--set KEY=VALUE ...]

The env is reset and stepped with random actions (warm-up excluded); then ``--repeats`` blocks of ``--steps`` env
steps and, on the state they leave, blocks of each term's own call (``term(env, **params)``, as the observation
manager makes it, before noise, clip and scale). Medians of the blocks, synchronised around each block.
"""

from __future__ import annotations

import argparse
import json
import statistics

from locomimic.cli.bench import _make_env, _sync, _time_blocks


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("task")
    p.add_argument("--num-envs", type=int, default=64)
    p.add_argument("--device", default="cpu")
    p.add_argument("--steps", type=int, default=5)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--set", action="append", default=[], help="env config override KEY=VALUE (repeatable)")
    p.add_argument("--json", default=None)
    args = p.parse_args(argv)
    import torch
    import yaml

    overrides = {k: yaml.safe_load(v) for k, _, v in (item.partition("=") for item in args.set)}  # as bench --set
    env = _make_env(args.task, args.num_envs, args.device, overrides)
    env.reset()
    action = torch.zeros(env.num_envs, env.num_actions, device=env.device)

    def step():
        action.normal_(0.0, 0.5)
        env.step(action)

    for _ in range(3):
        step()
    _sync(env.device)
    step_s = statistics.median(_time_blocks(step, args.steps, args.repeats, env.device))
    out = {"task": args.task, "num_envs": env.num_envs, "device": str(env.device), "env_step_s": step_s, "terms": {}}
    obs = env.observation_manager
    for group, terms in obs._terms.items():
        for name, term in terms.items():
            params = obs.groups[group].terms[name].params
            s = statistics.median(_time_blocks(lambda: term(env, **params), args.steps, args.repeats, env.device))
            out["terms"][f"{group}/{name}"] = {"s": s, "share_of_step": s / step_s}
    print(f"{args.task}, {env.num_envs} worlds, {env.device}: env step {step_s * 1e3:.2f} ms")
    for name, t in out["terms"].items():
        print(f"  {name:<28} {t['s'] * 1e3:9.3f} ms  {100 * t['share_of_step']:6.2f} % of the step")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=2)
    return out


if __name__ == "__main__":
    main()
