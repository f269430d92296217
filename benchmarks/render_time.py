"""Wall time of ``locomimic-play``'s rollout with a video, against the rollout alone and against the
renderer of another commit, interleaved in one process (the same env, policy and machine load).

    python benchmarks/render_time.py RUN_DIR [--task Tracking-Flat-G1-Play] [--steps 500] [--num-envs 4] \
        [--repeats 3] [--before REV]

Each repeat runs, in turn: the rollout without video; with ``--before``, the rollout as that commit's
``locomimic-play`` did it (its ``locomimic/envs/render.py``, every frame kept, written at the end); the
rollout as ``locomimic-play`` does it now (``locomimic.cli.play.rollout``). Rendering time is a
variant's time less the rollout's of the same repeat. Start-up (imports, env build, the GL probe) is
left out: it is the same for both.
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import torch

REPO = Path(__file__).resolve().parents[1]


def _renderer_of(rev: str):
    """``EnvRenderer`` of ``locomimic/envs/render.py`` at git revision ``rev``."""
    source = subprocess.run(["git", "show", f"{rev}:locomimic/envs/render.py"], cwd=REPO, check=True,
                            capture_output=True, text=True).stdout
    path = Path(tempfile.mkdtemp()) / "render_before.py"
    path.write_text(source)
    spec = importlib.util.spec_from_file_location("render_before", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.EnvRenderer


def _rollout_before(env, runner, steps: int, video: Path, renderer_cls) -> None:
    """The video rollout of ``locomimic-play`` up to this change: a frame per step kept in a list, written at the end."""
    env.eval_mode()
    obs, _ = env.reset()
    renderer, frames = renderer_cls(env), []
    for _ in range(steps):
        obs, *_ = env.step(runner.act(obs, deterministic=True))
        frames.append(renderer.render(world=0))
    renderer.write(frames, video, fps=round(1.0 / env.step_dt))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("run_dir")
    parser.add_argument("--task", default=None, help="default: the run's own task")
    parser.add_argument("--steps", type=int, default=500)
    parser.add_argument("--num-envs", type=int, default=4)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--before", default=None, help="git revision whose renderer to time too")
    args = parser.parse_args()

    import contextlib
    import io

    from locomimic.cli.play import rollout
    from locomimic.cli.runners import load_run
    from locomimic.utils.gl import gl_backend

    torch.set_num_threads(1)
    backend = gl_backend()
    env, runner, resolved = load_run(args.run_dir, device="cpu", num_envs=args.num_envs, task=args.task)
    before = _renderer_of(args.before) if args.before else None
    out = Path(tempfile.mkdtemp())
    variants = {"rollout": lambda: rollout(env, runner, args.steps)}
    if before is not None:
        variants[f"video before ({args.before})"] = lambda: _rollout_before(env, runner, args.steps, out / "b.mp4", before)
    variants["video now"] = lambda: rollout(env, runner, args.steps, str(out / "a.mp4"))
    times: dict[str, list[float]] = {name: [] for name in variants}
    for _ in range(args.repeats):
        for name, run in variants.items():
            start = time.perf_counter()
            with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(io.StringIO()):
                run()
            times[name].append(time.perf_counter() - start)
    task = args.task or resolved["task"]
    print(f"render_time {task} | {env.num_envs} envs | {args.steps} steps | MUJOCO_GL={backend} | {args.repeats} repeats")
    for name, values in times.items():
        render = [v - r for v, r in zip(values, times["rollout"])]
        extra = "" if name == "rollout" else f"   rendering median {statistics.median(render):7.1f} s"
        print(f"  {name:<28} median {statistics.median(values):7.1f} s   spread {min(values):.1f} - {max(values):.1f}{extra}")


if __name__ == "__main__":
    sys.exit(main())
