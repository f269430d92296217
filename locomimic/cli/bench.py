"""``locomimic-bench {sim,env,ppo,sac,tdmpc2}``: throughput tables (and JSON) measured on this machine.

Warm-up (compilation, graph capture) is excluded; each figure is the median of ``--repeats``
timed blocks with its spread (min-max); the device and library versions are printed with it.
The ppo, sac and tdmpc2 benches build the registered agent's runner as ``locomimic-train`` does
(:func:`locomimic.cli.runners.build_runner`) and time only its public methods (``learn``,
``collect``, ``update``, ``act``).
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from pathlib import Path


def _sync(device) -> None:
    import torch
    import warp as wp

    if str(device).startswith("cuda"):
        torch.cuda.synchronize()
    wp.synchronize()


def _environment(device) -> dict:
    import mujoco
    import mujoco_warp
    import torch
    import warp as wp

    card = torch.cuda.get_device_name(0) if str(device).startswith("cuda") else platform.processor() or platform.machine()
    return {
        "device": str(device),
        "card": card,
        "torch": torch.__version__,
        "mujoco": mujoco.__version__,
        "mujoco_warp": getattr(mujoco_warp, "__version__", "4.0.0"),
        "warp": wp.__version__,
    }


def _time_blocks(fn, steps: int, repeats: int, device) -> list[float]:
    """Seconds per call of ``fn`` in each of ``repeats`` blocks of ``steps`` calls."""
    out = []
    for _ in range(repeats):
        _sync(device)
        t = time.perf_counter()
        for _ in range(steps):
            fn()
        _sync(device)
        out.append((time.perf_counter() - t) / steps)
    return out


def _summary(per_call: list[float], items: int) -> dict:
    rates = sorted(items / s for s in per_call)
    return {"median": statistics.median(rates), "min": rates[0], "max": rates[-1]}


def _make_env(task: str, num_envs: int, device: str, overrides: dict | None = None):
    from locomimic.cli.overrides import apply_env_overrides
    from locomimic.envs import ManagerBasedRlEnv
    from locomimic.registry import get_task

    cfg = apply_env_overrides(get_task(task).env_cfg(), {**(overrides or {}), "num_envs": num_envs})
    return ManagerBasedRlEnv(cfg, device=device)


def bench_sim(args) -> dict:
    """Raw physics steps/s (worlds x steps per second) of a task's model or an MJCF file."""
    import mujoco

    from locomimic.sim import Simulation, SimulationCfg

    if args.model.endswith(".xml"):
        model = mujoco.MjModel.from_xml_path(args.model)
        sim = Simulation(model, args.num_envs, args.device, SimulationCfg(timestep=model.opt.timestep))
    else:
        sim = _make_env(args.model, args.num_envs, args.device, args.overrides).sim
    sim.step(1)  # compile + capture
    per = _time_blocks(lambda: sim.step(1), args.steps, args.repeats, sim.device)
    return {"physics_steps_per_s": _summary(per, args.num_envs)}


def bench_env(args) -> dict:
    """Env steps/s of a registered task with all managers and random actions; share outside physics; the
    seconds to build the env once imports and kernels are warm (``build_s``: the model, the managers, a
    motion dataset's clips read and checked), timed on a second build."""
    import torch

    _make_env(args.model, args.num_envs, args.device, args.overrides)  # warm-up: imports, kernels, caches
    start = time.perf_counter()
    env = _make_env(args.model, args.num_envs, args.device, args.overrides)
    build_s = time.perf_counter() - start
    env.reset()
    action = torch.zeros(env.num_envs, env.num_actions, device=env.device)

    def env_step():
        action.normal_(0.0, 0.5)
        env.step(action)

    def physics():
        env.sim.step(env.cfg.decimation)

    for _ in range(3):
        env_step()
        physics()
    env_per = _time_blocks(env_step, args.steps, args.repeats, env.device)
    phys_per = _time_blocks(physics, args.steps, args.repeats, env.device)
    env_med, phys_med = statistics.median(env_per), statistics.median(phys_per)
    out = {
        "env_steps_per_s": _summary(env_per, env.num_envs),
        "physics_only_env_steps_per_s": _summary(phys_per, env.num_envs),
        "outside_physics_share": max(0.0, 1.0 - phys_med / env_med),
        "build_s": build_s,
    }
    return out


def _make_runner(args, env):
    """The ``--agent``'s runner (registered; default: the bench's name) with the task's defaults for it and
    the ``--agent-set`` overrides (dotted keys, e.g. ``algorithm.learning_rate``), and that config (a dict);
    the runner writes nothing."""
    from omegaconf import OmegaConf

    from locomimic.cli.runners import build_runner
    from locomimic.registry import agent_config

    node = OmegaConf.create(agent_config(args.agent, args.model))
    for key, value in args.agent_overrides.items():  # a key the agent does not know: its runner refuses it
        OmegaConf.update(node, key, value, merge=True)
    cfg = OmegaConf.to_container(node)
    return build_runner(env, args.agent, cfg, None, str(env.device), {"backend": "none"}), cfg


def _config_fields(cfg: dict, args, *names: str):
    """The agent config's values of ``names`` that the bench reads; a config without them fails naming them."""
    from locomimic.utils.config import ConfigError

    missing = [n for n in names if n not in cfg]
    if missing:
        raise ConfigError(f"--agent {args.agent}: the {args.bench} bench reads {', '.join(names)} of the agent's "
                          f"config, which has no {', '.join(missing)}")
    return [cfg[n] for n in names]


def bench_ppo(args) -> dict:
    """Seconds per on-policy iteration split into collection (``collect``) and learning (``update``)."""
    env = _make_env(args.model, args.num_envs, args.device, args.overrides)
    runner, _ = _make_runner(args, env)
    runner.learn(1)  # warm-up (and the policy in training mode)
    collect, learn = [], []
    for _ in range(args.repeats):  # an update consumes the rollout of the collect before it
        collect += _time_blocks(runner.collect, 1, 1, env.device)
        learn += _time_blocks(runner.update, 1, 1, env.device)
    return {
        "collect_s": statistics.median(collect),
        "learn_s": statistics.median(learn),
        "iteration_s": statistics.median([c + l for c, l in zip(collect, learn)]),
    }


def bench_sac(args) -> dict:
    """SAC / MeanSAC (``--agent meansac``): env steps/s of collection and gradient updates/s, timed apart.

    The blocks call the runner's own collection and update steps (``collect`` / ``update``) once the
    buffer holds ``learning_starts`` iterations, so the update figure is the steady state of training.
    """
    env = _make_env(args.model, args.num_envs, args.device, args.overrides)
    runner, cfg = _make_runner(args, env)
    starts, steps, updates, batch = _config_fields(
        cfg, args, "learning_starts", "num_steps_per_iteration", "num_updates_per_iteration", "batch_size")
    runner.learn(starts + 2)  # fill the buffer; the first updates allocate and warm up
    collect = _time_blocks(runner.collect, args.steps, args.repeats, env.device)
    update = _time_blocks(runner.update, args.steps, args.repeats, env.device)
    return {
        "collect_env_steps_per_s": _summary(collect, env.num_envs * steps),
        "updates_per_s": _summary(update, updates),
        "iteration_s": statistics.median(collect) + statistics.median(update),
        "batch_size": batch,
    }


def bench_tdmpc2(args) -> dict:
    """TD-MPC2: planning latency per env step (MPPI over all envs), env steps/s of collection, updates/s."""
    env = _make_env(args.model, args.num_envs, args.device, args.overrides)
    runner, cfg = _make_runner(args, env)
    seed_iterations, updates, batch = _config_fields(
        cfg, args, "seed_iterations", "updates_per_collect", "batch_size")
    runner.learn(seed_iterations + 2)  # random seed phase, then planned steps and updates warm up
    runner.act(env.obs, deterministic=False)  # the planner of ``act`` is made on its first call
    plan = _time_blocks(lambda: runner.act(env.obs, deterministic=False), args.steps, args.repeats, env.device)
    collect = _time_blocks(runner.collect, args.steps, args.repeats, env.device)
    update = _time_blocks(runner.update, max(1, args.steps // 4), args.repeats, env.device)
    return {
        "plan_ms_per_env_step": statistics.median(plan) * 1e3,
        "collect_env_steps_per_s": _summary(collect, env.num_envs),
        "updates_per_s": _summary(update, updates),
        "batch_size": batch,
    }


BENCHES = {"sim": bench_sim, "env": bench_env, "ppo": bench_ppo, "sac": bench_sac, "tdmpc2": bench_tdmpc2}
AGENT_BENCHES = ("ppo", "sac", "tdmpc2")
"""The benches that time a runner: by default the registered agent of the bench's name (``--agent``)."""


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(prog="locomimic-bench", description=__doc__.splitlines()[0])
    p.add_argument("bench", choices=sorted(BENCHES))
    p.add_argument("--model", "--task", dest="model", default="Cartpole", help="registered task or MJCF path")
    p.add_argument("--num-envs", type=int, default=1024)
    p.add_argument("--device", default="auto")
    p.add_argument("--torch-threads", default="auto", type=lambda v: int(v) if v.isdigit() else v,
                   help="CPU threads of torch: auto (1), all or a number")
    p.add_argument("--steps", type=int, default=100, help="timed calls per repeat")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--json", type=Path, default=None, help="also write the result here")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="env config override, e.g. --set motion_file=clip.npz, or a folder / manifest of clips "
                        "(repeatable)")
    p.add_argument("--agent", default=None,
                   help="registered agent the ppo / sac / tdmpc2 bench times (default: the bench's name; "
                        "e.g. sac --agent meansac)")
    p.add_argument("--agent-set", action="append", default=[], metavar="KEY=VALUE",
                   help="agent config override, e.g. --agent-set batch_size=4096 (repeatable)")
    args = p.parse_args(argv)
    import yaml

    def pairs(items: list[str], flag: str) -> dict:
        out = {}
        for item in items:
            key, sep, value = item.partition("=")
            if not sep:
                p.error(f"{flag} {item!r}: expected KEY=VALUE")
            out[key] = yaml.safe_load(value)
        return out

    args.overrides = pairs(args.set, "--set")
    args.agent_overrides = pairs(args.agent_set, "--agent-set")
    if args.bench in AGENT_BENCHES:
        args.agent = args.agent or args.bench
    elif args.agent or args.agent_overrides:
        p.error(f"--agent / --agent-set: the {args.bench} bench times no agent")
    from locomimic.cli.settings import resolve_device
    from locomimic.utils.config import ConfigError, report_error

    from locomimic.utils.config import writable_file
    from locomimic.utils.files import write_text_atomic

    try:
        if args.json:
            args.json = writable_file(args.json, "--json")  # before the bench: an unwritable path costs no run
        from locomimic.utils.threads import set_torch_threads

        args.torch_threads = set_torch_threads(args.torch_threads, "--torch-threads")
        args.device = resolve_device(args.device)
        result = BENCHES[args.bench](args)
    except (ConfigError, KeyError, ValueError) as e:
        sys.exit(report_error("locomimic-bench", e))
    if str(args.device).startswith("cuda"):
        import torch

        result["peak_gpu_memory_gb"] = torch.cuda.max_memory_allocated() / 2**30
    agent = args.agent
    record = {"bench": args.bench, "model": args.model, "num_envs": args.num_envs, "torch_threads": args.torch_threads,
              **({"agent": agent, "agent_overrides": args.agent_overrides} if agent else {}),
              **_environment(args.device), **result}
    what = f"{args.bench} ({agent})" if agent and agent != args.bench else args.bench
    print(f"locomimic-bench {what} | {args.model} | {args.num_envs} envs | {record['card']} ({record['device']})")
    for key, value in result.items():
        if isinstance(value, dict):
            print(f"  {key:<32} median {value['median']:>14,.0f}   spread {value['min']:,.0f} - {value['max']:,.0f}")
        else:
            print(f"  {key:<32} {value:.4g}")
    print(f"  torch {record['torch']} | mujoco {record['mujoco']} | mujoco_warp {record['mujoco_warp']} | warp {record['warp']}")
    if args.json:
        try:
            write_text_atomic(args.json, json.dumps(record, indent=2))
        except ConfigError as e:
            sys.exit(report_error("locomimic-bench", e))


if __name__ == "__main__":
    main()
