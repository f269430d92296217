"""Hydra multirun over reward scale x learning rate x network size for BC-seeded walker PPO.

``python -m locomimic.tasks.passive_walker.curriculum.sweep -m [demos=DEMOS.npz] [axis=v1,v2 ...]`` (grid and
defaults: ``conf/sweep/passive_walker.yaml``). Each job: BC (MSE) for its network size on the demos,
BC-seeded PPO for ``iterations``, one deterministic 10 s evaluation, ``result.json`` in the job
folder. :class:`SweepSummary` (a Hydra callback) gathers them into ``summary.md`` and ``sweep.png``.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

import locomimic
from locomimic.conf import CONF_DIR
from locomimic.tasks.passive_walker.curriculum.bc import BcCfg, train_bc
from locomimic.tasks.passive_walker.curriculum.demos import Demos, collect
from locomimic.tasks.passive_walker.curriculum.evaluation import evaluate, frozen_actor, markdown_table
from locomimic.tasks.passive_walker.curriculum.finetune import PpoStageCfg, train_ppo

COLUMNS = {
    "reward_scale": "Reward scale", "learning_rate": "LR", "net": "Network", "parameters": "Actor params",
    "falls": "Falls", "progress_per_step": "Progress / step [m]", "bc_progress_per_step": "BC progress / step [m]",
    "wall_s": "Wall [s]",
}  # fmt: skip


def run_job(cfg: DictConfig, out: Path) -> dict:
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    hidden = tuple(cfg.nets[cfg.net])
    if cfg.demos:
        demos = Demos.load(cfg.demos)
    else:
        pipe = OmegaConf.load(CONF_DIR / "pipeline" / "passive_walker.yaml").demos
        env = locomimic.make("PassiveWalker", num_envs=pipe.num_envs, device=cfg.device, seed=cfg.seed)
        demos, _ = collect(env, pipe.steps, tuple(pipe.action_noise), seed=cfg.seed)
    train, held = demos.split(0.2, cfg.seed)
    bc = train_bc(train, held, "mse", BcCfg(hidden_dims=hidden, epochs=cfg.bc_epochs, seed=cfg.seed)).policy
    stage = PpoStageCfg(
        num_envs=cfg.num_envs, iterations=cfg.iterations, reward_scale=cfg.reward_scale, learning_rate=cfg.learning_rate,
        hidden_dims=hidden, init_std=0.01, imitation_coef=10.0, anneal_iterations=cfg.iterations,
        critic_warmup_iterations=cfg.critic_warmup_iterations, episode_length_s=cfg.episode_length_s, seed=cfg.seed,
        eval_interval=max(cfg.iterations, 1),
    )  # fmt: skip
    run = train_ppo(stage, bc, device=cfg.device)
    env = locomimic.make("PassiveWalker", num_envs=2 * cfg.eval_worlds, device=cfg.device,
                         episode_length_s=cfg.episode_length_s, seed=cfg.seed)  # fmt: skip
    stats = evaluate(env, {"ppo": frozen_actor(run.runner.alg.get_policy()), "bc": bc.act}, seed=cfg.seed + 1000)
    final, start = stats["ppo"].summary(), stats["bc"].summary()
    result = {
        "reward_scale": float(cfg.reward_scale), "learning_rate": float(cfg.learning_rate), "net": cfg.net,
        "parameters": bc.num_parameters(), "iterations": int(cfg.iterations), **final,
        "bc_progress_per_step": start["progress_per_step"], "bc_falls": start["falls"],
        "wall_s": round(time.perf_counter() - t0, 1),
    }  # fmt: skip
    out.mkdir(parents=True, exist_ok=True)
    (out / "result.json").write_text(json.dumps(result, indent=2))
    return result


class SweepSummary(Callback):
    """At the end of a multirun: ``summary.md`` (one row per job) and ``sweep.png`` in the sweep folder."""

    def on_multirun_end(self, config: DictConfig, **kwargs) -> None:
        root = Path(config.hydra.sweep.dir)
        rows = [json.loads(p.read_text()) for p in sorted(root.glob("*/result.json"))]
        if not rows:
            return
        rows.sort(key=lambda r: (r["net"], r["reward_scale"], r["learning_rate"]))
        note = f"BC-seeded PPO, {rows[0]['iterations']} iterations per job; final deterministic evaluation\n\n"
        (root / "summary.md").write_text(note + markdown_table(rows, COLUMNS))
        plot_sweep(rows, root / "sweep.png")
        print(f"[sweep] {len(rows)} jobs -> {root / 'summary.md'}", flush=True)


def plot_sweep(rows: list[dict], out_png: Path) -> Path:
    from locomimic.tasks.passive_walker.curriculum.plots import plt, save_figure

    fig, ax = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    for (key, other), a in zip((("reward_scale", "learning_rate"), ("learning_rate", "reward_scale")), ax):
        for net in sorted({r["net"] for r in rows}):
            for value in sorted({r[other] for r in rows}):
                pts = sorted((r[key], r["progress_per_step"]) for r in rows if r["net"] == net and r[other] == value)
                a.plot(*zip(*pts), "o-", label=f"{net}, {other} {value:g}")
        a.set(xlabel=key, ylabel="final progress / step [m]", xscale="log" if key == "learning_rate" else "linear")
        a.legend(fontsize=8)
        a.grid(alpha=0.3)
    fig.suptitle("Sweep: final deterministic progress per step")
    return save_figure(fig, out_png)


@hydra.main(config_path=str(CONF_DIR / "sweep"), config_name="passive_walker", version_base=None)
def main(cfg: DictConfig) -> None:
    result = run_job(cfg, Path(HydraConfig.get().runtime.output_dir))
    print(f"[sweep] {result}", flush=True)


if __name__ == "__main__":
    main()
