"""SAC, MeanSAC and TD-MPC2 on the walker, seeded with the FSM expert's transitions or from scratch.

``locomimic-pipeline passive_walker_offpolicy`` (``conf/pipeline/passive_walker_offpolicy.yaml``):

1. **Demos**: the FSM expert's transitions (:func:`.demos.collect_transitions`, DART noise on the executed
   targets), written to ``offpolicy_demos.npz``, the file each seeded run's ``agent.demos.source`` reads.
2. **Training**: for every runner and seed, a seeded run (``agent.demos``: the pre-filled buffer, the
   annealed batch share and behaviour-cloning weight, TD-MPC2's pre-training) and a scratch run, same
   seed, same env steps, same evaluations (:class:`.evaluation.RideAlongEval`: 8 worlds run a frozen
   deterministic snapshot for one full episode every ``eval_interval`` iterations; the evaluations still
   running when training ends are run to their end).
3. **Final evaluation**: one deterministic episode per world of every final policy, in one env.

Artefacts: ``offpolicy_demos.npz``, ``offpolicy/<agent>-<arm>-seed<k>/model_<it>.pt``, ``offpolicy_table.md``,
``offpolicy_curves_<agent>.png``, ``offpolicy_final_eval.md``, ``summary.json``.

*First stable gait* is the first snapshot whose evaluation worlds all walked the full episode, reported
in training env steps (iteration x training worlds; one env step per iteration). The demonstrations are
not counted: the expert is free, as for BC-seeded PPO. TD-MPC2 is evaluated (and by default trained)
with its policy prior: MPPI costs about 0.2 s per env step on this CPU at 32 worlds (measured).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf

import locomimic
from locomimic.envs import ManagerBasedRlEnv
from locomimic.tasks.passive_walker.curriculum.demos import collect_transitions
from locomimic.tasks.passive_walker.curriculum.evaluation import RideAlongEval, StableGait, WalkerEpisodes, evaluate, markdown_table
from locomimic.tasks.passive_walker.curriculum.finetune import eval_groups
from locomimic.tasks.passive_walker.curriculum.plots import plot_ppo_curves
from locomimic.tasks.passive_walker.walker_env_cfg import PassiveWalkerEnvCfg
from locomimic.utils.threads import set_torch_threads

TABLE_COLUMNS = {
    "label": "Run", "seeds": "Seeds", "steps_to_stable": "Env steps to first stable gait",
    "progress_per_step": "Final progress / step [m]", "progress_std": "± std", "distance_m": "Final distance [m]",
    "falls": "Final falls", "wall_s": "Wall-clock [s]",
}  # fmt: skip
NAMES = {"sac": "SAC", "meansac": "MeanSAC", "tdmpc2": "TD-MPC2"}


@dataclass
class OffPolicyRun(StableGait):
    agent: str
    seeded: bool
    seed: int
    runner: object
    evals: list[tuple[int, WalkerEpisodes]]
    steps_per_iteration: int
    wall_s: float

    @property
    def key(self) -> str:
        return f"{self.agent}-{'seeded' if self.seeded else 'scratch'}-seed{self.seed}"


def agent_cfg(cfg, agent: str, seed: int, demos_path: Path | None) -> dict:
    """The agent's registered defaults < the pipeline's ``agents.<agent>`` < the seed < (seeded) ``seeded.<agent>``
    with the demonstrations file as its source."""
    over = OmegaConf.to_container(cfg.agents[agent])
    merged = OmegaConf.merge(locomimic.agent_config(agent), over, {"seed": seed})
    if demos_path is not None:
        demos = {**OmegaConf.to_container(cfg.seeded[agent]), "source": str(demos_path), "task": "PassiveWalker"}
        merged = OmegaConf.merge(merged, {"demos": demos})
    return OmegaConf.to_container(merged)


def snapshot(runner, group: str = "policy"):
    """A frozen deterministic copy of ``runner``'s policy as an evaluation actor."""
    policy = runner.frozen_policy()
    device = runner.device

    def act(obs):
        return policy(obs[group].cpu()).to(device)

    return act


def train(cfg, agent: str, seed: int, demos_path: Path | None, out: Path) -> OffPolicyRun:
    """One run of ``agent`` (seeded when ``demos_path`` is given) with ride-along evaluations."""
    t = cfg.train
    env_cfg = PassiveWalkerEnvCfg(seed=seed, episode_length_s=cfg.episode_length_s)
    groups = eval_groups(env_cfg, t.eval_interval, 1)
    env_cfg.scene.num_envs = t.num_envs + groups * t.eval_worlds
    torch.manual_seed(seed)
    env = ManagerBasedRlEnv(env_cfg, device=cfg.device)
    evals = RideAlongEval(env, t.num_envs, groups, t.eval_worlds, t.eval_interval)
    t0 = time.perf_counter()
    runner = locomimic.make_runner(agent, evals.train_view(), agent_cfg(cfg, agent, seed, demos_path), log_dir=None,
                                   device=cfg.device)  # fmt: skip
    runner.prepare()  # read the demonstrations (TD-MPC2: and pre-train) before the first snapshot
    it = 0
    while it < t.iterations:
        evals.maybe_start(it, snapshot=lambda: snapshot(runner))
        chunk = min(t.eval_interval - it % t.eval_interval, t.iterations - it)
        runner.learn(chunk)
        it += chunk
    wall = time.perf_counter() - t0
    run = OffPolicyRun(agent, demos_path is not None, seed, runner, list(evals.finish(complete=True)), t.num_envs, wall)
    folder = out / "offpolicy" / run.key
    folder.mkdir(parents=True, exist_ok=True)
    runner.save(folder / f"model_{runner.current_iteration}.pt")
    return run


def stage_demos(cfg, out: Path) -> tuple[Path, dict]:
    d = cfg.demos
    env = locomimic.make("PassiveWalker", num_envs=d.num_envs, device=cfg.device, episode_length_s=cfg.episode_length_s,
                         seed=cfg.seed)  # fmt: skip
    t0 = time.perf_counter()
    demos = collect_transitions(env, d.num_envs * d.steps, tuple(d.action_noise), seed=cfg.seed)
    collect_s = time.perf_counter() - t0
    path = demos.save(out / "offpolicy_demos.npz")
    ended = demos.terminated.any(0)
    return path, {"transitions": len(demos), "collect_s": round(collect_s, 1), "worlds_fell": int(ended.sum()),
                  "worlds": demos.num_worlds}  # fmt: skip


def stage_final(cfg, runs: list[OffPolicyRun]) -> dict[str, dict]:
    actors = {run.key: snapshot(run.runner) for run in runs}
    env = locomimic.make("PassiveWalker", num_envs=cfg.final_eval_worlds * len(actors), device=cfg.device,
                         episode_length_s=cfg.episode_length_s, seed=cfg.seed)  # fmt: skip
    return {k: v.summary() for k, v in evaluate(env, actors, seed=cfg.seed + 1000).items()}


def table(runs: list[OffPolicyRun], final: dict, out: Path, end_steps: int) -> list[dict]:
    """``offpolicy_table.md`` and one figure per runner (the ride-along evaluations, then the final one at
    ``end_steps``); returns the rows."""
    rows = []
    for agent in dict.fromkeys(r.agent for r in runs):
        for seeded in (True, False):
            arm = [r for r in runs if r.agent == agent and r.seeded == seeded]
            if not arm:
                continue
            finals = [final[r.key] for r in arm]
            progress = np.array([f["progress_per_step"] for f in finals])
            rows.append({
                "label": f"{NAMES.get(agent, agent)} {'seeded' if seeded else 'scratch'}", "agent": agent,
                "seeded": seeded, "seeds": len(arm),
                "steps_to_stable": ", ".join("not reached" if r.steps_to_stable is None else f"{r.steps_to_stable:,}"
                                             for r in arm),
                "steps_to_stable_list": [r.steps_to_stable for r in arm],
                "progress_per_step": float(progress.mean()),
                "progress_std": float(progress.std()) if len(arm) > 1 else finals[0]["progress_per_step_std"],
                "distance_m": float(np.mean([f["distance_m"] for f in finals])),
                "falls": f"{sum(f['falls'] for f in finals)} / {sum(f['worlds'] for f in finals)}",
                "wall_s": round(float(np.mean([r.wall_s for r in arm])), 1),
            })  # fmt: skip
        plot_ppo_curves({f"{'seeded' if r.seeded else 'scratch'}-seed{r.seed}": curve(r, final[r.key], end_steps)
                         for r in runs if r.agent == agent}, out / f"offpolicy_curves_{agent}.png")  # fmt: skip
    note = ("Stable gait: every ride-along evaluation world walks the full episode without a fall (deterministic "
            "snapshot). Env steps: training steps (the expert's demonstrations are not counted). Progress / step: "
            "distance over the steps of a full episode. ± std: over seeds, or over evaluation worlds when there "
            "is one seed. Final falls: over all seeds' evaluation worlds.\n\n")  # fmt: skip
    (out / "offpolicy_table.md").write_text(note + markdown_table(rows, TABLE_COLUMNS))
    return rows


def curve(run: OffPolicyRun, final: dict, end_steps: int) -> list[tuple[float, float, float]]:
    """``(env steps, progress per step, fall fraction)`` of every evaluation of ``run``, the final one last."""
    points = [(it * run.steps_per_iteration, s.summary()["progress_per_step"], float(s.fell.float().mean()))
              for it, s in run.evals]  # fmt: skip
    return points + [(end_steps, final["progress_per_step"], final["falls"] / final["worlds"])]


def run_offpolicy(cfg, out: Path) -> dict:
    """Every stage into ``out``; returns the summary (also ``summary.json``)."""
    set_torch_threads(cfg.torch_threads)
    t0, timing = time.perf_counter(), {}
    demos_path, demos = stage_demos(cfg, out)
    timing["demos"] = round(time.perf_counter() - t0, 1)
    runs = []
    for agent in cfg.train.runners:
        for seed in cfg.train.seeds:
            for path in (demos_path, None):
                run = train(cfg, agent, seed, path, out)
                runs.append(run)
                seen = "; ".join(f"{it * run.steps_per_iteration}: {s.summary()['falls']} fell, {s.summary()['episode_s']:.1f} s"
                                 for it, s in run.evals)  # fmt: skip
                print(f"[offpolicy] {run.key}: first stable gait at {run.steps_to_stable} env steps, {run.wall_s:.0f} s "
                      f"(evaluations at env steps {seen})", flush=True)  # fmt: skip
    timing["train"] = round(time.perf_counter() - t0 - sum(timing.values()), 1)
    final = stage_final(cfg, runs)
    rows = table(runs, final, out, int(cfg.train.iterations * cfg.train.num_envs))
    columns = {"policy": "Policy", "falls": "Falls", "episode_s": "Episode [s]", "distance_m": "Distance [m]",
               "progress_per_step": "Progress / step [m]"}  # fmt: skip
    (out / "offpolicy_final_eval.md").write_text(markdown_table([{"policy": k, **v} for k, v in final.items()], columns))
    timing["final_eval"] = round(time.perf_counter() - t0 - sum(timing.values()), 1)
    evals = {r.key: [(it * r.steps_per_iteration, s.summary()) for it, s in r.evals] for r in runs}
    summary = {"run_dir": str(out), "demos": demos, "rows": rows, "final": final, "evals": evals,
               "env_steps_per_run": int(cfg.train.iterations * cfg.train.num_envs), "timing_s": timing,
               "total_s": round(time.perf_counter() - t0, 1)}  # fmt: skip
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    return summary


def format_summary(s: dict) -> str:
    d = s["demos"]
    lines = [f"[locomimic-pipeline] done in {s['total_s']:.0f} s ({', '.join(f'{k} {v:.0f} s' for k, v in s['timing_s'].items())})",
             f"  demos: {d['transitions']} expert transitions in {d['collect_s']:.1f} s ({d['worlds_fell']} of "
             f"{d['worlds']} worlds fell)"]  # fmt: skip
    for r in s["rows"]:
        lines.append(f"  {r['label']}: first stable gait at {r['steps_to_stable']} env steps (of "
                     f"{s['env_steps_per_run']:,}); final {r['progress_per_step']:.4f} ± {r['progress_std']:.4f} m/step, "
                     f"{r['falls']} falls, {r['wall_s']:.0f} s")  # fmt: skip
    lines.append(f"  artefacts in {s['run_dir']}")
    return "\n".join(lines)
