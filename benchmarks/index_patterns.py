"""Time the indexing patterns of the env step against their equivalents, on the step's shapes.

    python benchmarks/index_patterns.py [--num-envs 64] [--repeats 7] [--number 200]

Shapes are those of Tracking-Flat-G1 (the G1: 30 bodies after the world body, 29 joints, 14 tracked
bodies, a motion of 15 bodies): the simulator's buffers ``[N, nbody, 3 | 4 | 6]`` read through a
slice of the robot's bodies (a non-contiguous view), the reference ``[N, 15, C]`` and the motion
library's frames ``[F, 15, C]``. Each row prints the median time of one call in microseconds and
whether the equivalent equals the pattern bitwise. CPU by default (``--device``).
"""

from __future__ import annotations

import argparse
import statistics
import timeit

import torch


def _cases(n: int, dev: str) -> list[tuple[str, callable, callable]]:
    """(pattern, the step's expression, an equivalent) on random tensors of the step's shapes."""
    g = torch.Generator().manual_seed(0)
    rnd = lambda *s: torch.randn(*s, generator=g).to(dev)  # noqa: E731
    nbody, bodies, frames = 31, slice(1, 31), 500
    xpos, xquat, cvel = rnd(n, nbody, 3), rnd(n, nbody, 4), rnd(n, nbody, 6)
    body_pos, body_quat = xpos[:, bodies], xquat[:, bodies]  # EntityData's views (consecutive bodies)
    tracked = torch.tensor([0, 3, 6, 9, 11, 13, 15, 17, 19, 21, 23, 25, 27, 29], device=dev)
    ref_pos, ref_quat = rnd(n, 15, 3), rnd(n, 15, 4)
    motion_ids = torch.arange(1, 15, device=dev)
    lib_pos, lib_quat, lib_joint = rnd(frames, 15, 3), rnd(frames, 15, 4), rnd(frames, 29)
    a = torch.randint(frames, (n,), generator=g).to(dev)
    per_clip, clip_ids = torch.randint(1, 9, (1,), generator=g).to(dev), torch.zeros(n, dtype=torch.long, device=dev)
    qpos = rnd(n, 36)
    joints, joint_list = rnd(n, 29), [1, 2, 7, 8]  # a SceneEntityCfg's resolved joint ids (a Python list)
    geom_column, contact_geom = torch.randint(-1, 30, (71,), generator=g).to(dev), torch.randint(71, (35 * n, 2), generator=g).to(dev)
    w = torch.arange(0, n, 4, device=dev)
    return [
        ("robot body_pos_w[:, ids] (view [N,30,3])", lambda: body_pos[:, tracked], lambda: body_pos.index_select(1, tracked)),
        ("robot body_quat_w[:, ids] (view [N,30,4])", lambda: body_quat[:, tracked], lambda: body_quat.index_select(1, tracked)),
        ("xquat[:, ids] (contiguous [N,31,4])", lambda: xquat[:, tracked + 1], lambda: xquat.index_select(1, tracked + 1)),
        ("cvel[:, slice][:, ids] ([N,30,6])", lambda: cvel[:, bodies][:, tracked], lambda: cvel[:, bodies].index_select(1, tracked)),
        ("ref body_pos_w[:, ids] ([N,15,3])", lambda: ref_pos[:, motion_ids], lambda: ref_pos.index_select(1, motion_ids)),
        ("ref body_quat_w[:, ids] ([N,15,4])", lambda: ref_quat[:, motion_ids], lambda: ref_quat.index_select(1, motion_ids)),
        ("library body_pos_w[a] ([F,15,3])", lambda: lib_pos[a], lambda: lib_pos.index_select(0, a)),
        ("library body_quat_w[a] ([F,15,4])", lambda: lib_quat[a], lambda: lib_quat.index_select(0, a)),
        ("library joint_pos[a] ([F,29])", lambda: lib_joint[a], lambda: lib_joint.index_select(0, a)),
        ("per-clip table[clip_ids] ([C])", lambda: per_clip[clip_ids], lambda: per_clip.index_select(0, clip_ids)),
        ("joint_pos[:, list] ([N,29])", lambda: joints[:, joint_list],
         lambda: joints.index_select(1, torch.tensor(joint_list, device=dev))),
        ("geom_column[geom[:, side]] ([71], 35 N)", lambda: geom_column[contact_geom[:, 0]],
         lambda: geom_column.index_select(0, contact_geom[:, 0])),
        ("qpos[:, slice] ([N,36])", lambda: qpos[:, 7:36], lambda: qpos.narrow(1, 7, 29)),
        ("xquat[w[:, None], ids] ([N,31,4])", lambda: xquat[w[:, None], tracked],
         lambda: xquat.index_select(0, w).index_select(1, tracked)),
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--num-envs", type=int, default=64)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--number", type=int, default=200, help="calls per timed block")
    args = parser.parse_args()
    print(f"torch {torch.__version__}, {args.device}, {torch.get_num_threads()} threads, {args.num_envs} worlds")
    print(f"{'pattern':44s} {'step us':>9s} {'equiv us':>9s} {'ratio':>6s}  bitwise")
    sync = torch.cuda.synchronize if args.device.startswith("cuda") else (lambda: None)
    for name, old, new in _cases(args.num_envs, args.device):
        equal = torch.equal(old(), new())
        times = []
        for fn in (old, new):
            fn()
            t = timeit.repeat(lambda: (fn(), sync()), number=args.number, repeat=args.repeats)
            times.append(statistics.median(t) / args.number * 1e6)
        print(f"{name:44s} {times[0]:9.1f} {times[1]:9.1f} {times[0] / times[1]:6.2f}  {equal}")


if __name__ == "__main__":
    main()
