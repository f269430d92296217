"""Kernel-launching torch ops per env step of a task (CPU profiler count), the launch budget of the step.

    python benchmarks/count_kernels.py Tracking-Flat-G1

On the GPU each of these ops is one kernel launch (a few microseconds of host time each, at any
num_envs), so this count, not the CPU step time, is what the manager code costs there. View ops
(slicing, reshapes of contiguous tensors) launch nothing and are left out.
"""
import collections
import sys

import torch

import locomimic.tasks  # noqa: F401  (registers the tasks)
from locomimic.envs import ManagerBasedRlEnv
from locomimic.registry import get_task
task = sys.argv[1] if len(sys.argv) > 1 else "Tracking-Flat-G1"
cfg = get_task(task).env_cfg(); cfg.scene.num_envs = 8
env = ManagerBasedRlEnv(cfg, device="cpu")
env.reset()
a = torch.zeros(8, env.num_actions)
for _ in range(3): env.step(a)
from torch.profiler import profile, ProfilerActivity
VIEWS = {"aten::as_strided","aten::select","aten::slice","aten::view","aten::unsqueeze","aten::expand","aten::reshape","aten::narrow","aten::unbind","aten::t","aten::permute","aten::alias","aten::detach","aten::squeeze","aten::flatten","aten::transpose","aten::empty","aten::empty_strided","aten::_unsafe_view","aten::lift_fresh","aten::unflatten","aten::resize_","aten::empty_like","aten::_reshape_alias","aten::split","aten::chunk","aten::result_type","aten::item","aten::_local_scalar_dense","aten::is_nonzero","aten::view_as","aten::expand_as","aten::contiguous","aten::split_with_sizes","aten::squeeze_","aten::unsqueeze_","aten::set_", "aten::numpy_T", "aten::broadcast_tensors","aten::matrix_H", "aten::_has_compatible_shallow_copy_type", "aten::detach_", "aten::to", "aten::_to_copy"}
N = 10
with profile(activities=[ProfilerActivity.CPU]) as prof:
    for _ in range(N): env.step(a)
cnt = collections.Counter()
for e in prof.events():
    if e.name.startswith("aten::") and e.name not in VIEWS and not any(c.name.startswith("aten::") and c.name not in VIEWS for c in e.cpu_children):
        cnt[e.name] += 1
print(task, "kernel-launching aten ops per env step:", sum(cnt.values())/N)
for k, v in cnt.most_common(12): print(f"  {k:28s} {v/N:7.1f}")
