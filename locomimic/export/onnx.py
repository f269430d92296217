"""Export ``obs -> actions`` modules to ONNX with deployment metadata, and check them with onnxruntime.

Metadata values are stored as strings in the model's ``metadata_props`` (lists comma-separated,
numbers with full precision), the convention mjlab / BeyondMimic deployment stacks read.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
import onnx
import torch
from torch import nn


def format_metadata(value: Any) -> str:
    if isinstance(value, (list, tuple)):
        return ",".join(format_metadata(v) for v in value)
    if isinstance(value, float):
        return repr(float(value))
    if isinstance(value, torch.Tensor):
        return format_metadata(value.detach().cpu().flatten().tolist())
    return str(value)


def export_onnx(
    module: nn.Module,
    obs_dim: int,
    path: str | Path,
    metadata: dict[str, Any] | None = None,
    opset: int = 18,
    extra_inputs: dict[str, tuple[int, ...]] | None = None,
) -> Path:
    """Trace ``module`` (``obs [B, obs_dim] -> actions [B, A]``) to ``path``; returns the path.

    ``extra_inputs`` names further inputs (e.g. ``{"time_step": (1,)}``) passed after ``obs``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    module = copy.deepcopy(module).to("cpu").eval()
    inputs = [torch.zeros(1, obs_dim)]
    names = ["obs"]
    for name, shape in (extra_inputs or {}).items():
        inputs.append(torch.zeros(1, *shape))
        names.append(name)
    tmp = path.with_suffix(".tmp.onnx")
    torch.onnx.export(
        module,
        tuple(inputs),
        str(tmp),
        input_names=names,
        output_names=["actions"],
        opset_version=opset,
        dynamic_axes={n: {0: "batch"} for n in names + ["actions"]},
        dynamo=False,
    )
    model = onnx.load(str(tmp))
    for key, value in (metadata or {}).items():
        entry = model.metadata_props.add()
        entry.key, entry.value = key, format_metadata(value)
    onnx.checker.check_model(model)
    onnx.save(model, str(tmp))
    tmp.replace(path)
    return path


def export_policy(
    module: nn.Module,
    obs_dim: int,
    path: str | Path,
    env=None,
    metadata: dict[str, Any] | None = None,
    probe: torch.Tensor | None = None,
    atol: float = 1e-5,
) -> float:
    """What every runner's ``export_onnx`` does: export ``module`` with the env's deployment metadata
    (when ``env`` is a manager-based env), check onnxruntime against torch, return the max error.

    ``probe`` should be observations the env produced (the runners pass their latest batch); it
    defaults to wide-ranged random observations, which also exercise normalisers and saturating
    output squashes, but can amplify float rounding past ``atol`` through a normaliser whose
    statistics saw nearly constant inputs.
    """
    meta = env_metadata(env) if env is not None and hasattr(env, "observation_manager") else {}
    meta.update(metadata or {})
    export_onnx(module, obs_dim, path, meta)
    if probe is None:
        probe = torch.randn(64, obs_dim, generator=torch.Generator().manual_seed(0)) * 3.0
    return check_onnx_parity(module, path, probe, atol=atol)


def read_metadata(path: str | Path) -> dict[str, str]:
    return {p.key: p.value for p in onnx.load(str(path)).metadata_props}


def check_onnx_parity(module: nn.Module, path: str | Path, obs: torch.Tensor, atol: float = 1e-5) -> float:
    """Max abs difference between torch and onnxruntime actions on ``obs``; raises if above ``atol``."""
    import onnxruntime as ort

    module = copy.deepcopy(module).to("cpu").eval()
    obs = obs.detach().cpu().float()
    with torch.no_grad():
        expected = module(obs).numpy()
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    got = session.run(["actions"], {"obs": obs.numpy()})[0]
    err = float(np.abs(got - expected).max())
    if err > atol:
        raise RuntimeError(f"ONNX export {path}: onnxruntime differs from torch by {err:.3g} (> {atol})")
    return err


def env_metadata(env) -> dict[str, Any]:
    """Deployment metadata of an env: joint names, gains, default pose, action scale, observation names."""
    from locomimic.managers import JointPositionAction

    meta: dict[str, Any] = {}
    obs_mgr = env.observation_manager
    meta["observation_names"] = obs_mgr.term_names.get("policy", [])
    meta["observation_dims"] = [obs_mgr.term_dims["policy"][n] for n in meta["observation_names"]]
    joints: dict[str, list] = {k: [] for k in ("joint_names", "joint_stiffness", "joint_damping", "default_joint_pos", "action_scale")}
    for name in env.action_manager.term_names:  # every joint-position term, in action order
        term = env.action_manager.get_term(name)
        if isinstance(term, JointPositionAction):
            model = env.scene.mj_model
            ids = term.ctrl_ids.tolist()
            entity = env.scene[term.cfg.entity_name]
            nominal = dict(zip(entity.joint_names, entity.default_joint_pos_list))  # not a randomized world's
            joints["joint_names"] += term.joint_names
            joints["joint_stiffness"] += [float(model.actuator_gainprm[i, 0]) for i in ids]
            joints["joint_damping"] += [float(-model.actuator_biasprm[i, 2]) for i in ids]
            joints["default_joint_pos"] += [nominal[j] if term.cfg.use_default_offset else 0.0 for j in term.joint_names]
            joints["action_scale"] += term.scale.tolist()
    if joints["joint_names"]:
        meta.update(joints)
    meta["action_names"] = meta.get("joint_names", [f"action_{i}" for i in range(env.num_actions)])
    meta["command_names"] = env.command_manager.term_names
    meta["step_dt"] = float(env.step_dt)
    for name in env.command_manager.term_names:  # e.g. the motion command's anchor and body names
        extra = getattr(env.command_manager.get_term(name), "export_metadata", None)
        if callable(extra):
            meta.update(extra())
    return meta
