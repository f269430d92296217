"""The passive-walker curriculum end to end: demos -> BC (4 losses) -> BC-seeded PPO [-> scratch PPO].

Configured by ``conf/pipeline/passive_walker.yaml`` (``--quick``: ``passive_walker_quick.yaml``);
run by ``locomimic-pipeline passive_walker``. Every artefact lands in one run folder:

    config.yaml  demos.npz  gait.png  bc_<loss>.pt  bc_table.md  bc_curves.png
    ppo/<label>-seed<k>/model_<it>.pt  ppo_table.md  ppo_curves.png  final_eval.md
    policy.onnx  sim2sim.json  replay.mp4  summary.json

The last stage runs ``policy.onnx`` in plain MuJoCo from its metadata alone (``locomimic-deploy
sim2sim``, :mod:`locomimic.deploy`) and sets its episode beside the training env's evaluation of
the same policy.
"""

from __future__ import annotations

import contextlib
import json
import time
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf

import locomimic
from locomimic.robots.passive_walker import ACTION_JOINT_NAMES, ACTION_LIMITS, WALKER_ACTUATORS
from locomimic.tasks.passive_walker.curriculum.bc import BcCfg, BcPolicy, compare_losses
from locomimic.tasks.passive_walker.curriculum.demos import collect
from locomimic.tasks.passive_walker.curriculum.evaluation import evaluate, frozen_actor, markdown_table
from locomimic.tasks.passive_walker.curriculum.finetune import PpoRun, PpoStageCfg, train_ppo
from locomimic.tasks.passive_walker.curriculum.plots import plot_gait, plot_ppo_curves
from locomimic.tasks.passive_walker.walker_env_cfg import PassiveWalkerEnvCfg
from locomimic.utils.threads import set_torch_threads

PPO_COLUMNS = {
    "label": "Run", "seeds": "Seeds", "steps_to_stable": "Env steps to first stable gait",
    "progress_per_step": "Final progress / step [m]", "progress_std": "± std", "distance_m": "Final distance [m]",
    "falls": "Final falls",
    "wall_s": "Wall-clock [s]",
}  # fmt: skip


def make_env(cfg, num_envs: int):
    return locomimic.make("PassiveWalker", num_envs=num_envs, device=cfg.device, episode_length_s=cfg.episode_length_s,
                          seed=cfg.seed)  # fmt: skip


def stage_demos(cfg, out: Path) -> dict:
    demos, log = collect(make_env(cfg, cfg.demos.num_envs), cfg.demos.steps, tuple(cfg.demos.action_noise), seed=cfg.seed)
    demos.save(out / "demos.npz")
    plot_gait(log, out / "gait.png", window_s=min(2.0, float(log["t"][-1])), who="FSM expert (demo world 0)")
    return {"pairs": len(demos), "collect_s": round(demos.collect_s, 1), "demos": demos}


def stage_bc(cfg, out: Path, demos) -> dict:
    bc_cfg = BcCfg(**{k: v for k, v in OmegaConf.to_container(cfg.bc).items() if k != "eval_worlds"}, seed=cfg.seed)
    rows = compare_losses(demos, lambda n: make_env(cfg, n), out, bc_cfg, eval_worlds=cfg.bc.eval_worlds, seed=cfg.seed)
    best = min(rows, key=lambda r: (r["falls"], -r["progress_per_step"]))  # walks first, then fastest
    return {"rows": rows, "best": best["loss"], "best_path": out / f"bc_{best['loss'].replace('+', '_')}.pt"}


def stage_ppo(cfg, out: Path, bc_path: Path | None, label: str) -> list[PpoRun]:
    arm = cfg.ppo.bc_seeded if bc_path is not None else cfg.ppo.scratch
    common = {k: v for k, v in OmegaConf.to_container(cfg.ppo).items() if k not in ("seeds", "bc_seeded", "scratch")}
    runs = []
    for seed in cfg.ppo.seeds:
        stage = PpoStageCfg(**common, **OmegaConf.to_container(arm), episode_length_s=cfg.episode_length_s, seed=seed)
        bc = BcPolicy.load(bc_path, cfg.device) if bc_path is not None else None
        runs.append(train_ppo(stage, bc, log_dir=out / "ppo" / f"{label}-seed{seed}", device=cfg.device, label=label))
    return runs


def stage_final(cfg, out: Path, arms: dict[str, list[PpoRun]], bc_path: Path) -> dict:
    """One deterministic episode per world for every final policy (and the BC seed), in one env;
    the replay video follows world 0 (the first BC-seeded run's policy)."""
    actors = {f"{label}-seed{seed}": frozen_actor(r.runner.alg.get_policy())
              for label, runs in arms.items() for seed, r in zip(cfg.ppo.seeds, runs)}  # fmt: skip
    actors["bc"] = BcPolicy.load(bc_path, cfg.device).act
    env = make_env(cfg, cfg.final_eval_worlds * len(actors))
    renderer = video = None
    stride = max(1, round(0.02 / env.step_dt))  # 50 fps
    if cfg.video:
        from locomimic.envs.render import EnvRenderer
        from locomimic.utils.video import VideoWriter

        renderer = EnvRenderer(env, width=480, height=360)
        renderer.camera.distance, renderer.camera.elevation = 3.5, -5.0  # side view, the horizon in frame
        video = VideoWriter(out / "replay.mp4", fps=round(1.0 / (env.step_dt * stride)))

    def record(env) -> None:
        if video is not None and int(env.episode_length_buf[0]) % stride == 0 and video.frames < env.max_episode_length:
            video.append(renderer.render(world=0))

    with video or contextlib.nullcontext():
        stats = evaluate(env, actors, seed=cfg.seed + 1000, on_step=record)
    rows = [{"policy": k, **v.summary()} for k, v in stats.items()]
    columns = {"policy": "Policy", "falls": "Falls", "episode_s": "Episode [s]", "distance_m": "Distance [m]",
               "progress_per_step": "Progress / step [m]"}  # fmt: skip
    (out / "final_eval.md").write_text(markdown_table(rows, columns))
    return {k: v.summary() for k, v in stats.items()}


def ppo_table(arms: dict[str, list[PpoRun]], final: dict, seeds: list[int], out: Path) -> list[dict]:
    rows, curves = [], {}
    for label, runs in arms.items():
        finals = [final[f"{label}-seed{seed}"] for seed in seeds]
        progress = np.array([f["progress_per_step"] for f in finals])
        stable = [r.steps_to_stable for r in runs]
        rows.append({
            "label": label, "seeds": len(runs),
            "steps_to_stable": ", ".join("not reached" if s is None else f"{s:,}" for s in stable),
            "progress_per_step": float(progress.mean()),
            "progress_std": float(progress.std()) if len(runs) > 1 else finals[0]["progress_per_step_std"],
            "distance_m": float(np.mean([f["distance_m"] for f in finals])),
            "falls": sum(f["falls"] for f in finals), "wall_s": round(float(np.mean([r.wall_s for r in runs])), 1),
        })  # fmt: skip
        for seed, r in zip(seeds, runs):
            points = [(it * r.steps_per_iteration, s.summary()["progress_per_step"], float(s.fell.float().mean()))
                      for it, s in r.evals]  # fmt: skip
            curves[f"{label}-seed{seed}"] = points
    note = ("Stable gait: every ride-along evaluation world walks the full episode without a fall (deterministic "
            "snapshot). Progress / step: distance over the steps of a full episode (a fall ends progress). "
            "± std: over seeds, or over evaluation worlds when there is one seed.\n\n")  # fmt: skip
    (out / "ppo_table.md").write_text(note + markdown_table(rows, PPO_COLUMNS))
    plot_ppo_curves(curves, out / "ppo_curves.png")
    return rows


def export_policy(run: PpoRun, out: Path) -> Path:
    """ONNX of the final actor (parity-checked); the three action terms' joints and gains are named explicitly."""
    gains = {a.joint_names_expr[0]: (a.stiffness, a.damping) for a in WALKER_ACTUATORS}
    kp = [gains["hip"][0] if j == "hip" else gains[".*_knee"][0] for j in ACTION_JOINT_NAMES]
    kd = [gains["hip"][1] if j == "hip" else gains[".*_knee"][1] for j in ACTION_JOINT_NAMES]
    meta = {"joint_names": list(ACTION_JOINT_NAMES), "action_names": list(ACTION_JOINT_NAMES), "joint_stiffness": kp,
            "joint_damping": kd, "action_limits": list(ACTION_LIMITS), "default_joint_pos": [0.0, 0.0, 0.0],
            "action_scale": [1.0, 1.0, 1.0]}  # fmt: skip
    path = out / "policy.onnx"
    run.runner.export_onnx(path, metadata=meta)  # returns the torch / onnxruntime difference, not the path
    return path


def stage_sim2sim(cfg, out: Path, onnx_path: Path, walker: dict) -> dict:
    """The exported policy in classic MuJoCo (one world, the nominal start), against its training-env evaluation."""
    from locomimic.deploy import run_sim2sim

    report = run_sim2sim(onnx_path, seconds=float(cfg.episode_length_s))
    (out / "sim2sim.json").write_text(json.dumps(report, indent=2))
    keys = ("episode_s", "falls", "distance_m", "ended_by", "wall_s")
    training_env = {k: walker[k] for k in ("episode_s", "falls", "worlds", "distance_m")}
    return {**{k: report[k] for k in keys}, "training_env": training_env,
            "distance_difference_m": report["distance_m"] - walker["distance_m"]}  # fmt: skip


def run_pipeline(cfg, out: Path, compare: bool) -> dict:
    """All stages into ``out``; returns the summary (also written to ``summary.json``)."""
    set_torch_threads(cfg.torch_threads)
    torch.manual_seed(cfg.seed)
    t0, timing = time.perf_counter(), {}

    def lap(name: str) -> None:
        timing[name] = round(time.perf_counter() - t0 - sum(timing.values()), 1)

    demos = stage_demos(cfg, out)
    lap("demos")
    bc = stage_bc(cfg, out, demos["demos"])
    lap("bc")
    arms = {"bc-seeded": stage_ppo(cfg, out, bc["best_path"], "bc-seeded")}
    if compare:
        arms["scratch"] = stage_ppo(cfg, out, None, "scratch")
    lap("ppo")
    final = stage_final(cfg, out, arms, bc["best_path"])
    rows = ppo_table(arms, final, list(cfg.ppo.seeds), out)
    onnx_path = export_policy(arms["bc-seeded"][0], out)
    lap("final_eval_export")
    walker = final[f"bc-seeded-seed{cfg.ppo.seeds[0]}"]
    sim2sim = stage_sim2sim(cfg, out, onnx_path, walker)
    lap("sim2sim")
    check = final_check(walker, checked_s=float(cfg.episode_length_s))
    summary = {
        "run_dir": str(out), "demo_pairs": demos["pairs"], "demo_collect_s": demos["collect_s"],
        "bc": bc["rows"], "bc_seed": bc["best"], "ppo": rows, "final": final, "timing_s": timing,
        "total_s": round(time.perf_counter() - t0, 1), "onnx": str(onnx_path),
        "episode_s": float(cfg.episode_length_s), "final_check": check,
        "final_policy_walks": walks(check), "sim2sim": sim2sim,
    }  # fmt: skip
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    return summary


def final_check(walker: dict, checked_s: float, task_episode_s: float = PassiveWalkerEnvCfg.episode_length_s) -> dict:
    """What the final evaluation checked: the episode it ran (``checked_s``) against the task's own
    (``task_episode_s``, 10 s), and what the final policy did in it (``walker``: a ``WalkerEpisodes`` summary)."""
    return {"checked_s": checked_s, "task_episode_s": float(task_episode_s), "worlds": walker["worlds"],
            "falls": walker["falls"], "distance_m": walker["distance_m"]}  # fmt: skip


def walks(check: dict) -> bool:
    """The policy walks: no fall and forward progress over the task's whole episode, not a shorter one
    (a policy that stands 0.5 s may fall at 0.6 s)."""
    return check["checked_s"] >= check["task_episode_s"] and check["falls"] == 0 and check["distance_m"] > 0.0


def verdict(check: dict) -> str:
    """The summary's line on the final policy: what was checked, and "walks" only for the task's full episode."""
    c = check
    if walks(c):
        return (f"walks the task's full {c['task_episode_s']:g} s episode: no fall in {c['worlds']} of {c['worlds']} "
                f"worlds, {c['distance_m']:.2f} m")  # fmt: skip
    if c["falls"] or c["distance_m"] <= 0.0:
        return (f"does NOT walk: {c['falls']}/{c['worlds']} worlds fell within the {c['checked_s']:g} s checked, "
                f"{c['distance_m']:.2f} m")  # fmt: skip
    return (f"did not fall in {c['worlds']} worlds over the {c['checked_s']:g} s checked ({c['distance_m']:.2f} m), "
            f"shorter than the task's {c['task_episode_s']:g} s episode: walking was not checked "
            f"(episode_length_s={c['task_episode_s']:g}, the default without --quick, checks it)")  # fmt: skip


def format_summary(s: dict) -> str:
    lines = [f"[locomimic-pipeline] done in {s['total_s']:.0f} s ({', '.join(f'{k} {v:.0f} s' for k, v in s['timing_s'].items())})",
             f"  demos: {s['demo_pairs']} pairs in {s['demo_collect_s']:.1f} s"]  # fmt: skip
    for r in s["bc"]:
        lines.append(f"  BC {r['loss']:>7}: held-out MSE {r['heldout_mse']:.2e}, {r['falls']}/{r['worlds']} falls, "
                     f"{r['progress_per_step']:.4f} m/step")  # fmt: skip
    for r in s["ppo"]:
        lines.append(f"  PPO {r['label']}: final {r['progress_per_step']:.4f} ± {r['progress_std']:.4f} m/step, "
                     f"{r['falls']} falls, first stable gait ({s['episode_s']:g} s without a fall) at "
                     f"{r['steps_to_stable']} env steps, {r['wall_s']:.0f} s")  # fmt: skip
    lines.append(f"  final policy {verdict(s['final_check'])}; artefacts in {s['run_dir']}")
    m, t = s["sim2sim"], s["sim2sim"]["training_env"]
    lines.append(f"  sim2sim (plain MuJoCo, policy.onnx alone): {m['episode_s']:.2f} s, {m['falls']} fall(s), "
                 f"{m['distance_m']:.2f} m; training env: {t['episode_s']:.2f} s, {t['falls']}/{t['worlds']} falls, "
                 f"{t['distance_m']:.2f} m (difference {m['distance_difference_m']:+.2f} m)")  # fmt: skip
    return "\n".join(lines)
