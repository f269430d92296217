"""Where one env step's time goes outside physics: torch's CPU profiler around ``env.step``, by op.

    python benchmarks/step_profile.py Tracking-Flat-G1 --num-envs 64 --device cpu [--steps 20] [--top 25]

The env is reset and stepped with random actions (warm-up excluded), then ``--steps`` env steps are
profiled. Prints the ops with the most self CPU time, the physics (``sim.step`` / ``sim.forward``) as
one row each, and, for ``aten::index``, the input shapes (``record_shapes``) that cost the most.

``--managers-only`` instead times (no profiler) ``--repeats`` blocks of env steps whose physics
(``sim.step``, ``sim.forward``) is a no-op: the managers' own cost, free of the physics' spread on a
shared machine (the state stays put, so which worlds reset does not change between runs).
"""

from __future__ import annotations

import argparse
import statistics

import torch
from torch.profiler import ProfilerActivity, profile, record_function

from locomimic.cli.bench import _make_env, _time_blocks


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("task")
    p.add_argument("--num-envs", type=int, default=64)
    p.add_argument("--device", default="cpu")
    p.add_argument("--steps", type=int, default=20)
    p.add_argument("--top", type=int, default=25)
    p.add_argument("--managers-only", action="store_true", help="time env steps with the physics a no-op")
    p.add_argument("--repeats", type=int, default=9)
    args = p.parse_args(argv)
    env = _make_env(args.task, args.num_envs, args.device, {})
    env.reset()
    action = torch.zeros(env.num_envs, env.num_actions, device=env.device)
    if args.managers_only:
        env.sim.step = env.sim.forward = lambda *a, **k: None
        for _ in range(3):
            env.step(action.normal_(0.0, 0.5))
        blocks = sorted(_time_blocks(lambda: env.step(action.normal_(0.0, 0.5)), args.steps, args.repeats, env.device))
        print(f"{args.task}, {env.num_envs} worlds, {env.device}: managers-only env step median "
              f"{statistics.median(blocks) * 1e3:.3f} ms (min {blocks[0] * 1e3:.3f}, max {blocks[-1] * 1e3:.3f})")
        return
    for method in ("step", "forward"):  # the physics as one labelled range each
        fn = getattr(env.sim, method)
        setattr(env.sim, method, lambda *a, _fn=fn, _m=method, **k: _label(f"sim.{_m}", _fn, *a, **k))
    for _ in range(3):
        env.step(action.normal_(0.0, 0.5))
    with profile(activities=[ProfilerActivity.CPU], record_shapes=True) as prof:
        for _ in range(args.steps):
            with record_function("env.step"):
                env.step(action.normal_(0.0, 0.5))
    events = prof.key_averages()
    total = next(e for e in events if e.key == "env.step").cpu_time_total / args.steps
    physics = sum(e.cpu_time_total for e in events if e.key.startswith("sim.")) / args.steps
    print(f"{args.task}, {env.num_envs} worlds, {env.device}: env step {total / 1e3:.2f} ms, "
          f"physics {physics / 1e3:.2f} ms, outside physics {(total - physics) / 1e3:.2f} ms (per step)")
    ops = sorted((e for e in events if e.key.startswith("aten::")), key=lambda e: -e.self_cpu_time_total)
    print(f"{'op':32s} {'self ms/step':>12s} {'calls/step':>10s}")
    for e in ops[:args.top]:
        print(f"{e.key:32s} {e.self_cpu_time_total / args.steps / 1e3:12.3f} {e.count / args.steps:10.1f}")
    shapes = sorted((e for e in prof.key_averages(group_by_input_shape=True) if e.key == "aten::index"),
                    key=lambda e: -e.self_cpu_time_total)
    print("aten::index by input shape:")
    for e in shapes[:args.top]:
        print(f"  {e.self_cpu_time_total / args.steps / 1e3:8.3f} ms/step {e.count / args.steps:5.1f} calls  {e.input_shapes}")


def _label(name, fn, *args, **kwargs):
    with record_function(name):
        return fn(*args, **kwargs)


if __name__ == "__main__":
    main()
