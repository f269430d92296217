"""``locomimic-eval run_dir=RUN [num_envs=64] [episodes=N] [seed=0] [noise=false] [pushes=false] [clips=...] [output=...]``.

Deterministic evaluation of a trained policy, the way the LocoMimic report's Table 1 is stated:
mean return ± std and mean episode length ± std over finished episodes, plus, for tasks with a
motion command, the tracking errors averaged over each episode's steps, and on a motion dataset a
table of every clip (:func:`evaluate`). Observation noise and push events are off unless asked for;
motion commands play their clips in turn from their first frames (``sampling=sequence``, the
default), start from a clip's first frame drawn by weight (``sampling=start``) or uniformly in it
(``sampling=uniform``); ``clips='[walk_*,dance.npz]'`` evaluates only the clips matching those
patterns. Every env runs ``ceil(episodes / num_envs)`` full episodes; the result is printed and
written as JSON (default ``<run_dir>/eval.json``).
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import hydra
from omegaconf import DictConfig

from locomimic.conf import CONF_DIR


SAMPLING_CHOICES = (None, "sequence", "start", "uniform", "adaptive")


def eval_env_overrides(env_cfg, pushes: bool, sampling: str | None, clips: str | Sequence[str] | None = None) -> dict[str, Any]:
    """Overrides of a task's env config for evaluation and play: pushes off unless ``pushes``,
    motion commands sampling their starts as ``sampling`` says (None: as the run trained) and playing
    only the dataset clips matching ``clips`` (shell patterns over the clip names; None: all)."""
    from locomimic import mdp
    from locomimic.utils.config import ConfigError

    if sampling not in SAMPLING_CHOICES:
        raise ConfigError(f"sampling={sampling!r}: expected sequence, start, uniform, adaptive or null (the run's)")
    over: dict[str, Any] = {}
    if clips is not None:
        clips = [clips] if isinstance(clips, str) else [str(c) for c in clips]
        motion = [name for name, cmd in env_cfg.commands.items() if cmd is not None and hasattr(cmd, "clips")]
        if not motion:
            raise ConfigError(f"clips={clips}: the task has no motion command to select clips of")
        over.update({f"commands.{name}.clips": clips for name in motion})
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


def _dataset_term(trackers: dict[str, Any]):
    """The tracking term that plays several clips (``clip_names``, ``segments``, ``rewind``), or None."""
    for term in trackers.values():
        if len(getattr(term, "clip_names", ())) > 1:
            return term
    return None


def evaluate(env, runner, episodes: int | None = None, seed: int = 0, noise: bool = False) -> dict[str, Any]:
    """Roll out ``runner``'s deterministic policy until every env finished its share of ``episodes``.

    Tracking errors are the command's metrics, computed each step after the physics and before
    the clock advances, so they compare the robot with the reference of the same instant. On a motion
    dataset (several clips) every clip is also judged on its own: a *segment* is a world's time on one
    clip, from its start to the episode's end or the clip's; ``clips`` holds each clip's mean segment
    length, return, failure rate (segments ended by a termination) and tracking errors, ``dataset`` their
    means over the clips. Each env runs at least ``ceil(clips / num_envs)`` episodes, so with
    ``sampling=sequence`` every clip is played at least once.
    """
    import torch

    n, dev = env.num_envs, env.device
    episodes = n if episodes is None else int(episodes)
    if episodes < 1:
        raise ValueError(f"episodes: expected a positive number, got {episodes}")
    env.eval_mode(not noise)
    torch.manual_seed(seed)
    trackers = _tracking_terms(env)
    dataset = _dataset_term(trackers)
    if dataset is not None:
        dataset.rewind()  # the sequence of clips from its start: the same clips for the same seed
        episodes = max(episodes, len(dataset.clip_names))
    per_env = math.ceil(episodes / n)
    obs, _ = env.reset(seed=seed)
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
    segments = _Segments(n, len(err_keys), dev) if dataset is not None else None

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
            if segments is not None:
                segments.step(reward, errs, done, active, dataset)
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
    if segments is not None:
        keys = [key for _, key in err_keys]
        out["clips"], out["dataset"] = segments.summary(dataset, keys, env.step_dt)
    return out


class _Segments:
    """Per-world sums over the current clip segment (return, steps, tracking errors) and the finished
    segments' records, for :func:`evaluate`'s per-clip table."""

    def __init__(self, n: int, num_errors: int, device):
        import torch

        self.ret = torch.zeros(n, device=device)
        self.length = torch.zeros(n, device=device)  # env steps (rewards) of the segment
        self.err = torch.zeros(n, num_errors, device=device)
        self.err_steps = torch.zeros(n, device=device)
        self.rows: list[list[float]] = []  # clip, steps, return, failed, errors...

    def step(self, reward, errs, done, active, cmd) -> None:
        import torch

        self.ret += reward
        self.length += 1
        keep = (~done).float()  # a world that ends its episode holds its previous step's metrics
        self.err += errs * keep.unsqueeze(-1)
        self.err_steps += keep
        seg = cmd.segments
        ended = seg.ended
        record = ended & active
        if bool(record.any()):
            ids = record.nonzero().squeeze(-1)
            mean_err = self.err[ids] / self.err_steps[ids].clamp_min(1).unsqueeze(-1)
            table = torch.cat((torch.stack((seg.clip[ids].float(), self.length[ids], self.ret[ids],
                                            seg.failed[ids].float()), -1), mean_err), -1)
            self.rows += table.tolist()
        self.ret.masked_fill_(ended, 0.0)
        self.length.masked_fill_(ended, 0.0)
        self.err.masked_fill_(ended.unsqueeze(-1), 0.0)
        self.err_steps.masked_fill_(ended, 0.0)

    def summary(self, cmd, error_keys: list[str], step_dt: float) -> tuple[dict[str, Any], dict[str, Any]]:
        """``clips``: name -> segments, mean_length_s, clip_length_s, mean_return, failure_rate, tracking
        means; ``dataset``: the means of those over the clips played."""
        import torch

        rows = torch.tensor(self.rows, dtype=torch.float64).reshape(-1, 4 + len(error_keys))
        durations = cmd.motion.durations.tolist()
        clips: dict[str, Any] = {}
        for c, name in enumerate(cmd.clip_names):
            mine = rows[rows[:, 0] == c]
            if len(mine) == 0:
                continue
            means = mine.mean(0).tolist()
            clips[name] = {
                "segments": len(mine), "mean_length_s": means[1] * step_dt, "clip_length_s": durations[c],
                "mean_return": means[2], "failure_rate": means[3],
                "tracking": dict(zip(error_keys, means[4:])),
            }
        keys = ("mean_length_s", "mean_return", "failure_rate")
        played = list(clips.values())
        dataset = {"clips": len(played), "of": len(cmd.clip_names)}
        dataset |= {k: sum(v[k] for v in played) / max(len(played), 1) for k in keys}
        dataset["tracking"] = {k: sum(v["tracking"][k] for v in played) / max(len(played), 1) for k in error_keys}
        return clips, dataset


CLIP_TABLE_ERRORS = ("error_body_pos", "error_body_rot", "error_body_lin_vel", "error_joint_pos")
"""The tracking errors of the console's per-clip table (eval.json has all of them)."""
CLIP_TABLE_ROWS = 30
"""A dataset of more clips prints only the worst of them (highest failure rate, then shortest segments)."""


def format_clip_table(result: dict[str, Any]) -> list[str]:
    """The per-clip table of a dataset's evaluation, then the dataset's means (empty without ``clips``)."""
    clips = result.get("clips")
    if not clips:
        return []
    names = list(clips)
    shown = names
    if len(names) > CLIP_TABLE_ROWS:
        shown = sorted(names, key=lambda k: (-clips[k]["failure_rate"], clips[k]["mean_length_s"]))[:10]
    units = result.get("tracking_units", {})
    errors = [k for k in CLIP_TABLE_ERRORS if k in result["dataset"]["tracking"]]
    width = max(len("dataset mean"), *(len(k) for k in shown))
    head = f"{'clip':<{width}}  {'n':>3}  {'length s':>13}  {'return':>8}  {'fail':>5}"
    head += "".join(f"  {k.removeprefix('error_') + ' ' + units.get(k, ''):>16}" for k in errors)
    lines = ["", head]

    def row(name: str, v: dict, n: str, length: str) -> str:
        text = f"{name:<{width}}  {n:>3}  {length:>13}  {v['mean_return']:>8.3f}  {v['failure_rate']:>5.2f}"
        return text + "".join(f"  {v['tracking'][k]:>16.4f}" for k in errors)

    for name in shown:
        v = clips[name]
        lines.append(row(name, v, str(v["segments"]), f"{v['mean_length_s']:.2f} / {v['clip_length_s']:.2f}"))
    d = result["dataset"]
    lines.append(row("dataset mean", d, "", f"{d['mean_length_s']:.2f}"))
    if len(shown) < len(names):
        lines.append(f"({len(shown)} worst of {len(names)} clips shown; all of them in eval.json)")
    if d["clips"] < d["of"]:
        lines.append(f"({d['of'] - d['clips']} clips not played: raise episodes)")
    return lines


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
    return "\n".join(lines + format_clip_table(result))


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
        over = eval_env_overrides(get_task(task).env_cfg(), bool(cfg.pushes), cfg.sampling, cfg.clips)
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
