"""``locomimic-eval run_dir=RUN [num_envs=64] [episodes=N] [seed=0] [noise=false] [pushes=false] [output=...]``.

Deterministic evaluation of a trained policy, the way the LocoMimic report's Table 1 is stated:
mean return ± std and mean episode length ± std over finished episodes, plus, for tasks with a
motion command, the tracking errors averaged over each episode's steps. Observation noise and
push events are off unless asked for; motion commands start from the clip's first frame
(``sampling=start``) or uniformly (``sampling=uniform``). Every env runs ``ceil(episodes / num_envs)``
full episodes; the result is printed and written as JSON (default ``<run_dir>/eval.json``).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

import hydra
from omegaconf import DictConfig

from locomimic.conf import CONF_DIR


SAMPLING_CHOICES = (None, "start", "uniform", "adaptive")


def eval_env_overrides(env_cfg, pushes: bool, sampling: str | None) -> dict[str, Any]:
    """Overrides of a task's env config for evaluation and play: pushes off unless ``pushes``,
    motion commands sampling their starts as ``sampling`` says (None: as the run trained)."""
    from locomimic import mdp
    from locomimic.utils.config import ConfigError

    if sampling not in SAMPLING_CHOICES:
        raise ConfigError(f"sampling={sampling!r}: expected start, uniform, adaptive or null (the run's)")
    over: dict[str, Any] = {}
    if sampling is not None:
        for name, cmd in env_cfg.commands.items():
            if cmd is not None and hasattr(cmd, "sampling_mode"):
                over[f"commands.{name}.sampling_mode"] = sampling
    if not pushes:
        for name, event in env_cfg.events.items():
            is_push = event is not None and event.mode == "interval" and (
                event.func is mdp.push_by_setting_velocity or "push" in name
            )
            if is_push:  # never due within an episode (a None override would be ignored)
                over[f"events.{name}.interval_range_s"] = [1e9, 1e9]
    return over


def _tracking_terms(env) -> dict[str, Any]:
    """Command terms that report tracking errors (``tracking_errors()``, e.g. the motion command)."""
    return {
        name: env.command_manager.get_term(name)
        for name in env.command_manager.term_names
        if callable(getattr(env.command_manager.get_term(name), "tracking_errors", None))
    }


def evaluate(env, runner, episodes: int | None = None, seed: int = 0, noise: bool = False) -> dict[str, Any]:
    """Roll out ``runner``'s deterministic policy until every env finished its share of ``episodes``.

    Tracking errors are the command's metrics, computed each step after the physics and before
    the clock advances, so they compare the robot with the reference of the same instant.
    """
    import torch

    n, dev = env.num_envs, env.device
    episodes = n if episodes is None else int(episodes)
    if episodes < 1:
        raise ValueError(f"episodes: expected a positive number, got {episodes}")
    per_env = math.ceil(episodes / n)
    env.eval_mode(not noise)
    torch.manual_seed(seed)
    obs, _ = env.reset(seed=seed)
    trackers = _tracking_terms(env)
    reward_names = env.reward_manager.term_names
    term_names = env.termination_manager.term_names
    failures = [t for t in term_names if not env.termination_manager.cfgs[t].time_out]  # they win over time-outs

    finished = torch.zeros(n, dtype=torch.long, device=dev)
    ret = torch.zeros(n, device=dev)
    length = torch.zeros(n, device=dev)
    term_sums = torch.zeros(n, len(reward_names), device=dev)
    err_keys = [(c, k) for c, t in trackers.items() for k in t.tracking_errors()]
    err_sums = torch.zeros(n, len(err_keys), device=dev)
    records: dict[str, list] = {"return": [], "length": [], "terms": [], "errors": [], "ended_by": []}

    from locomimic.utils.progress import progress

    max_steps = per_env * env.max_episode_length + 1  # the bar's ETA is an upper bound: episodes may end early
    with progress(max_steps, "eval", unit="step") as bar:
        for _ in range(max_steps):
            if bool((finished >= per_env).all()):
                break
            obs, reward, terminated, truncated, _ = env.step(runner.act(obs, deterministic=True))
            active = finished < per_env
            done = terminated | truncated
            ret += reward
            length += 1
            term_sums += env.reward_manager.step_reward
            if err_keys:
                # a world that ends in this step still holds its previous step's metrics, counted already
                keep = (~done).float().unsqueeze(-1)
                errs = torch.stack([trackers[c].metrics[k] for c, k in err_keys], dim=-1)
                err_sums += errs * keep
            ending = done & active
            if bool(ending.any()):
                ids = ending.nonzero().squeeze(-1)
                records["return"] += ret[ids].tolist()
                records["length"] += length[ids].tolist()
                records["terms"] += term_sums[ids].tolist()
                steps = (length[ids] - 1).clamp_min(1).unsqueeze(-1)
                records["errors"] += (err_sums[ids] / steps).tolist()
                dones = {t: env.termination_manager.term_dones[t][ids].tolist() for t in term_names}
                for k in range(len(ids)):
                    ended = [t for t in failures if dones[t][k]] or [t for t in term_names if dones[t][k]]
                    records["ended_by"].append(ended[0] if ended else "nan_guard")
                bar.set_postfix_str(f"episodes {len(records['return'])}/{n * per_env}", refresh=False)
            finished += ending.long()
            d = done.unsqueeze(-1)
            ret.masked_fill_(done, 0.0)
            length.masked_fill_(done, 0.0)
            term_sums.masked_fill_(d, 0.0)
            err_sums.masked_fill_(d, 0.0)
            bar.update()
        bar.total = bar.n  # all episodes in: the bar ends full

    def mean_std(values: list[float]) -> tuple[float, float]:
        t = torch.tensor(values, dtype=torch.float64)
        return float(t.mean()), float(t.std(unbiased=False)) if len(values) > 1 else 0.0

    count = len(records["return"])
    mean_return, std_return = mean_std(records["return"])
    mean_length, std_length = mean_std(records["length"])
    out: dict[str, Any] = {
        "episodes": count,
        "mean_return": mean_return,
        "std_return": std_return,
        "mean_length": mean_length,
        "std_length": std_length,
        "max_episode_length": int(env.max_episode_length),
        "reward_terms": {name: mean_std([r[k] for r in records["terms"]])[0] for k, name in enumerate(reward_names)},
        "terminations": {name: records["ended_by"].count(name) / count for name in dict.fromkeys(records["ended_by"])},
    }
    if err_keys:
        out["tracking"] = {}
        for k, (c, key) in enumerate(err_keys):
            mean, std = mean_std([e[k] for e in records["errors"]])
            name = key if len(trackers) == 1 else f"{c}/{key}"
            out["tracking"][name] = {"mean": mean, "std": std}
        units = {k: u for t in trackers.values() for k, u in getattr(t, "error_units", {}).items()}
        out["tracking_units"] = units
    return out


def format_report(result: dict[str, Any]) -> str:
    lines = [
        f"episodes     {result['episodes']}",
        f"mean return  {result['mean_return']:.3f} ± {result['std_return']:.3f}",
        f"mean length  {result['mean_length']:.1f} ± {result['std_length']:.1f} (of {result['max_episode_length']})",
    ]
    units = result.get("tracking_units", {})
    for name, v in result.get("tracking", {}).items():
        unit = units.get(name.rsplit("/", 1)[-1], "")
        lines.append(f"{name:<22} {v['mean']:.4f} ± {v['std']:.4f} {unit}")
    return "\n".join(lines)


@hydra.main(config_path=str(CONF_DIR), config_name="eval", version_base=None)
def _main(cfg: DictConfig) -> None:
    from locomimic.utils.config import command_started

    command_started()  # Hydra accepted the command line: a crash from here on exits 1, not 2
    from locomimic.cli.run_folders import read_run_config, run_dir_arg
    from locomimic.cli.runners import load_run
    from locomimic.cli.settings import int_setting
    from locomimic.utils.config import ConfigError, report_error, writable_file
    from locomimic.utils.threads import set_torch_threads
    from locomimic.registry import get_task

    try:
        run_dir = run_dir_arg(cfg)
        set_torch_threads(cfg.torch_threads)
        int_setting("seed", cfg.seed, 0)
        if cfg.episodes is not None:
            int_setting("episodes", cfg.episodes, 1)
        task = read_run_config(run_dir)["task"]
        out = writable_file(cfg.output, "output") if cfg.output else writable_file(run_dir / "eval.json", "run_dir")
        over = eval_env_overrides(get_task(task).env_cfg(), bool(cfg.pushes), cfg.sampling)
        env, runner, resolved = load_run(run_dir, device=cfg.device, num_envs=cfg.num_envs,
                                         checkpoint=cfg.checkpoint, env_overrides=over, plan=cfg.plan)
    except (ConfigError, KeyError) as e:
        sys.exit(report_error("locomimic-eval", e))
    result = evaluate(env, runner, cfg.episodes, int(cfg.seed), bool(cfg.noise))
    from locomimic.rl import latest_checkpoint

    checkpoint = Path(cfg.checkpoint) if cfg.checkpoint else latest_checkpoint(run_dir)  # the file load_run loaded
    if not checkpoint.is_file():
        checkpoint = run_dir / checkpoint  # checkpoint=model_50.pt names a file of the run
    result = {
        "task": resolved["task"], "run_dir": str(run_dir), "checkpoint": str(checkpoint),
        "iteration": int(getattr(runner, "current_iteration", 0)), "num_envs": env.num_envs, "seed": int(cfg.seed),
        "noise": bool(cfg.noise), "pushes": bool(cfg.pushes), "sampling": cfg.sampling, "plan": cfg.plan, **result,
    }
    print(format_report(result))
    from locomimic.utils.files import write_text_atomic

    try:
        write_text_atomic(out, json.dumps(result, indent=2))
    except ConfigError as e:  # the disk filled during the rollout
        sys.exit(report_error("locomimic-eval", e))
    print(f"wrote {out}")


def main() -> None:
    from locomimic.utils.config import run_hydra_command

    run_hydra_command(_main)  # a command line Hydra refuses exits 2, like the command's own errors


if __name__ == "__main__":
    main()
