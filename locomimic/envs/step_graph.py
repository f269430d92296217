"""The whole env step as one CUDA graph: physics, managers and auto-reset in a single launch.

A G1 tracking step is ~1000 small kernels besides physics; launched one by one from Python they
cost more than the physics itself at a few thousand worlds. :class:`StepGraph` records one step
(torch ops and MuJoCo Warp kernels on the one stream the env already uses) with
``torch.cuda.graph``, told to warp as an external capture so that the solver's conditional
``capture_while`` loop and warp's temporaries are captured too, and replays it afterwards.

A replay reruns the recorded kernels on the recorded memory, so two rules make it equal to an
eager step:

* every tensor that carries state from one step to the next is updated in place (``copy_``,
  ``+=``, ``masked_fill_``), never rebound to a new tensor; :func:`rebound_tensors` checks this
  on the env before the capture, and the env stays eager (with a warning naming them) if not;
* Python values read by the terms (reward weights, term params, curriculum state) are constants
  of the recording: after changing one, call ``env.drop_step_graphs()``. Envs with curriculum
  terms are never captured.

Outputs are copied out of the graph's memory after each replay (the next replay overwrites
it), and the log scalars travel as one packed buffer.
"""

from __future__ import annotations

import dataclasses
import functools
import types
from collections.abc import Callable

import torch
import warp as wp
from tensordict import TensorDict

StepOutput = tuple[TensorDict, torch.Tensor, torch.Tensor, torch.Tensor, dict]

# Objects whose tensors are not env state, or that are too large to walk (simulator handles).
_OPAQUE_MODULES = ("mujoco", "warp", "mujoco_warp", "torch", "tensordict", "numpy", "onnx")
_NOT_WALKED = (type, types.FunctionType, types.MethodType, types.ModuleType, functools.partial)


def state_tensors(root, skip: tuple[str, ...] = ()) -> dict[str, int]:
    """``{attribute path: data pointer}`` of every tensor reachable from ``root``'s attributes.

    Walks instance attributes, dicts, lists, tuples and dataclasses (not simulator handles or
    modules); ``skip`` names top-level attributes to leave out (the step's outputs).
    """
    found: dict[str, int] = {}
    seen: set[int] = set()

    def walk(obj, path: str, depth: int) -> None:
        if isinstance(obj, torch.Tensor):
            found[path] = obj.data_ptr()
            return
        if depth > 8 or id(obj) in seen or obj is None or isinstance(obj, (str, bytes, int, float, bool)):
            return
        seen.add(id(obj))
        if isinstance(obj, dict):
            for k, v in obj.items():
                walk(v, f"{path}[{k!r}]", depth + 1)
        elif isinstance(obj, (list, tuple)):
            fields = getattr(obj, "_fields", None)  # NamedTuple: name the fields
            for i, v in enumerate(obj):
                walk(v, f"{path}.{fields[i]}" if fields else f"{path}[{i}]", depth + 1)
        elif dataclasses.is_dataclass(obj) and not isinstance(obj, type):
            for f in dataclasses.fields(obj):
                walk(getattr(obj, f.name, None), f"{path}.{f.name}", depth + 1)
        elif hasattr(obj, "__dict__") and not isinstance(obj, _NOT_WALKED):
            if type(obj).__module__.split(".")[0] in _OPAQUE_MODULES:
                return
            for k, v in vars(obj).items():
                if depth == 0 and k in skip:
                    continue
                walk(v, f"{path}.{k}", depth + 1)

    walk(root, "env", 0)
    return found


def rebound_tensors(before: dict[str, int], after: dict[str, int]) -> list[str]:
    """Paths present in both snapshots whose tensor was replaced rather than updated in place."""
    return sorted(p for p, ptr in before.items() if p in after and after[p] != ptr)


def pack_log(log: dict[str, torch.Tensor], device) -> tuple[list[tuple[str, torch.Size]], torch.Tensor]:
    """``(layout, buffer)``: the log's tensors flattened into one float buffer, and how to split it."""
    layout = [(key, torch.as_tensor(value).shape) for key, value in log.items()]
    parts = [torch.as_tensor(value, device=device).reshape(-1).float() for value in log.values()]
    return layout, torch.cat(parts) if parts else torch.zeros(0, device=device)


def unpack_log(layout: list[tuple[str, torch.Size]], buffer: torch.Tensor) -> dict[str, torch.Tensor]:
    """The log of :func:`pack_log` back from ``buffer``: views into it, one per key, in the original shapes."""
    log, start = {}, 0
    for key, shape in layout:
        size = shape.numel()
        log[key] = buffer[start:start + size].view(shape)
        start += size
    return log


class StepGraph:
    """One recorded env step for a fixed set of Python-side switches, replayed with new actions."""

    def __init__(self, body: Callable[[torch.Tensor], StepOutput], action: torch.Tensor, wp_device):
        with torch.inference_mode(False):  # written by every replay, inside inference mode (rsl-rl) or not
            self._action = action.clone()
        stream = torch.cuda.current_stream(action.device)  # warp's stream (set by Simulation)
        self._graph = torch.cuda.CUDAGraph()
        with torch.cuda.graph(self._graph, stream=stream, capture_error_mode="thread_local"):
            wp.capture_begin(device=wp_device, stream=wp_device.stream, external=True)
            try:
                obs, reward, terminated, truncated, extras = body(self._action)
                self._log_layout, self._log = pack_log(extras.get("log", {}), action.device)
            finally:
                # warp's record of the capture: it keeps the temporaries the graph uses alive
                self._wp_graph = wp.capture_end(device=wp_device, stream=wp_device.stream)
        self._outputs = (obs, reward, terminated, truncated, extras)

    def replay(self, action: torch.Tensor) -> StepOutput:
        """The recorded step on ``action``; every output is a fresh copy."""
        self._action.copy_(action)
        self._graph.replay()
        obs, reward, terminated, truncated, extras = self._outputs
        log = unpack_log(self._log_layout, self._log.clone())
        truncated = truncated.clone()
        out_extras = {"log": log, "time_outs": truncated}
        if "final_obs" in extras:
            out_extras["final_obs"] = extras["final_obs"].clone()
        return obs.clone(), reward.clone(), terminated.clone(), truncated, out_extras
