"""Export ``obs -> actions`` modules to ONNX with deployment metadata, and check them with onnxruntime.

Metadata values are stored as strings in the model's ``metadata_props`` (lists comma-separated,
numbers with full precision), the convention mjlab / BeyondMimic deployment stacks read; the term
tables (``observation_terms``, ``termination_terms``) are JSON and ``robot_mjcf`` is MJCF text.
``docs/deploy.md`` lists every key; ``locomimic.deploy`` runs a policy from them alone. Beside ours the
metadata has every key of mjlab's export (``run_path`` and the per-term ``observation_terms_*`` lists of
its ``get_base_metadata``), so a deploy stack written for mjlab's files reads ours unchanged.
"""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import onnx
import torch
from torch import nn

from locomimic.utils.config import cfg_to_dict
from locomimic.utils.files import atomic_path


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
    output_names: Sequence[str] = ("actions",),
) -> Path:
    """Trace ``module`` (``obs [B, obs_dim] -> actions [B, A]``) to ``path``; returns the path.

    ``extra_inputs`` names further inputs (e.g. ``{"time_step": (1,)}``) passed after ``obs``;
    ``output_names`` names the outputs, in the module's order. The file is written beside ``path`` and
    renamed over it once whole (:func:`~locomimic.utils.files.atomic_path`): a failed export leaves the old one.
    """
    module = copy.deepcopy(module).to("cpu").eval()
    inputs = [torch.zeros(1, obs_dim)]
    names = ["obs"]
    for name, shape in (extra_inputs or {}).items():
        inputs.append(torch.zeros(1, *shape))
        names.append(name)
    path = Path(path)
    with atomic_path(path) as tmp:
        torch.onnx.export(
            module,
            tuple(inputs),
            str(tmp),
            input_names=names,
            output_names=list(output_names),
            opset_version=opset,
            dynamic_axes={n: {0: "batch"} for n in [*names, *output_names]},
            dynamo=False,
        )
        model = onnx.load(str(tmp))
        for key, value in (metadata or {}).items():
            entry = model.metadata_props.add()
            entry.key, entry.value = key, format_metadata(value)
        onnx.checker.check_model(model)
        onnx.save(model, str(tmp))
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


def env_metadata(env, run_path: str = "local") -> dict[str, Any]:
    """Deployment metadata of an env: joints, gains, effort limits, default pose, action scale and clip,
    the observation and termination terms (also as mjlab's per-term lists), the robot's MJCF, and the
    commands' and action terms' own fields (their ``export_metadata()``).

    ``run_path`` is mjlab's key for where the policy came from (mjlab writes a W&B run path).
    """
    from locomimic.managers import JointPositionAction

    meta: dict[str, Any] = {"run_path": run_path}
    obs_mgr = env.observation_manager
    meta["observation_names"] = obs_mgr.term_names.get("policy", [])
    meta["observation_dims"] = [obs_mgr.term_dims["policy"][n] for n in meta["observation_names"]]
    if meta["observation_names"]:
        meta["observation_terms"] = json.dumps(_observation_terms(obs_mgr, "policy"))
    meta.update(_mjlab_term_lists(obs_mgr, "policy"))
    keys = ("joint_names", "joint_stiffness", "joint_damping", "joint_effort_limit", "default_joint_pos",
            "action_scale", "action_clip_min", "action_clip_max")  # fmt: skip
    joints: dict[str, list] = {k: [] for k in keys}
    robot = None
    for name in env.action_manager.term_names:  # every joint-position term, in action order
        term = env.action_manager.get_term(name)
        if isinstance(term, JointPositionAction):
            model = env.scene.mj_model
            ids = term.ctrl_ids.tolist()
            robot = robot or term.cfg.entity_name
            entity = env.scene[term.cfg.entity_name]
            nominal = dict(zip(entity.joint_names, entity.default_joint_pos_list))  # not a randomized world's
            lo, hi = term.cfg.clip if term.cfg.clip is not None else (-math.inf, math.inf)
            joints["joint_names"] += term.joint_names
            joints["joint_stiffness"] += [float(model.actuator_gainprm[i, 0]) for i in ids]
            joints["joint_damping"] += [float(-model.actuator_biasprm[i, 2]) for i in ids]
            joints["joint_effort_limit"] += [
                float(model.actuator_forcerange[i, 1]) if model.actuator_forcelimited[i] else math.inf for i in ids
            ]
            joints["default_joint_pos"] += [nominal[j] if term.cfg.use_default_offset else 0.0 for j in term.joint_names]
            joints["action_scale"] += term.scale.tolist()
            joints["action_clip_min"] += [float(lo)] * len(ids)
            joints["action_clip_max"] += [float(hi)] * len(ids)
    if joints["joint_names"]:
        meta.update(joints)
        meta["robot_mjcf"] = entity_mjcf(env, robot)
    terrain = env.scene.cfg.terrain
    meta["terrain"] = "none" if terrain is None else "plane" if terrain.generator is None else "generated"
    if terrain is not None:  # sim2sim stands a generated terrain's robot on a plane of the generator's friction
        meta["terrain_friction"] = list(terrain.friction if terrain.generator is None else terrain.generator.friction)
    meta["action_names"] = meta.get("joint_names", [f"action_{i}" for i in range(env.num_actions)])
    meta["command_names"] = env.command_manager.term_names
    layouts = {}  # what a deploy stack fills each command with, for the terms that say (e.g. a velocity command)
    for name in env.command_manager.term_names:
        layout = getattr(env.command_manager.get_term(name), "command_layout", None)
        if callable(layout):
            layouts[name] = layout()
    if layouts:
        meta["command_layout"] = json.dumps(layouts)
    meta["step_dt"] = float(env.step_dt)
    terminations = env.termination_manager
    meta["termination_terms"] = json.dumps({
        name: {"func": _func_name(c.func), "params": _jsonable(c.params)}
        for name, c in terminations.cfgs.items() if not c.time_out
    })  # fmt: skip
    for name in env.command_manager.term_names:  # e.g. the motion command's anchor and body names
        extra = getattr(env.command_manager.get_term(name), "export_metadata", None)
        if callable(extra):
            meta.update(extra())
    for name in env.action_manager.term_names:  # an action term's own layout, e.g. muscle names and range
        extra = getattr(env.action_manager.get_term(name), "export_metadata", None)
        if callable(extra):
            meta.update(extra())
    return meta


def _func_name(func) -> str:
    return getattr(func, "__name__", type(func).__name__)


def _jsonable(value: Any) -> Any:
    """Term parameters as JSON: an entity reference by its name and the joint / body names it selects."""
    from locomimic.scene import SceneEntityCfg

    if isinstance(value, SceneEntityCfg):
        out: dict[str, Any] = {"name": value.name}
        for key in ("joint_names", "body_names"):
            if getattr(value, key) is not None:
                out[key] = list(getattr(value, key))
        return out
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (bool, int, float, str)) or value is None:
        return value
    return cfg_to_dict(value)


def _observation_terms(obs_mgr, group: str) -> dict[str, dict]:
    """``{term: {"func", "params"[, "clip", "scale", "history_length"]}}`` of one observation group."""
    out = {}
    group_cfg = obs_mgr.groups[group]
    for name in obs_mgr.term_names[group]:
        cfg = group_cfg.terms[name]
        entry: dict[str, Any] = {"func": _func_name(cfg.func), "params": _jsonable(cfg.params)}
        if cfg.clip is not None:
            entry["clip"] = list(cfg.clip)
        if cfg.scale is not None:
            entry["scale"] = float(cfg.scale)
        history = _history_length(group_cfg, cfg)
        if history > 0:
            entry["history_length"] = history
        out[name] = entry
    return out


def _mjlab_term_lists(obs_mgr, group: str) -> dict[str, list]:
    """mjlab's per-term lists of one observation group, in ``observation_names`` order: the scale (1 where
    none), the clip as ``lo;hi`` (mjlab's sub-delimiter; ``-inf;inf`` where none), the history length, and
    whether the history is flattened (always 1: the manager stacks a term's frames into one flat vector,
    oldest first)."""
    names = obs_mgr.term_names.get(group, [])
    group_cfg = obs_mgr.groups.get(group)
    cfgs = [group_cfg.terms[n] for n in names]
    lo_hi = lambda clip: ";".join(format_metadata(float(x)) for x in (clip or (-math.inf, math.inf)))  # noqa: E731
    return {
        "observation_terms_scale": [1.0 if c.scale is None else float(c.scale) for c in cfgs],
        "observation_terms_clip": [lo_hi(c.clip) for c in cfgs],
        "observation_terms_history_length": [_history_length(group_cfg, c) for c in cfgs],
        "observation_terms_flatten_history_dim": [1] * len(names),
    }


def _history_length(group_cfg, term_cfg) -> int:
    """A term's history length: the group's when it sets one, else the term's."""
    return group_cfg.history_length if group_cfg.history_length is not None else term_cfg.history_length


def entity_mjcf(env, entity_name: str) -> str:
    """MJCF text of one entity as the env simulates it, for a deployment simulator to load alone.

    The entity's own spec with its joint armature, the env's physics options (timestep, gravity,
    integrator, solver and iterations) and a keyframe ``init`` of its initial state; no actuators
    (the metadata's gains define them), no floor, no randomization (nominal values).
    """
    from locomimic.scene.entity import add_pd_actuators

    ecfg = env.scene.cfg.entities[entity_name]
    entity = env.scene[entity_name]
    spec = ecfg.spec_fn()
    add_pd_actuators(spec, ecfg.actuators, owner=f"entity {entity_name!r}")  # sets the armature
    for actuator in list(spec.actuators):
        spec.delete(actuator)
    opt = env.sim.mj_model.opt
    for field in ("timestep", "gravity", "integrator", "solver", "iterations", "ls_iterations", "cone", "impratio",
                  "tolerance", "ls_tolerance", "noslip_iterations", "disableflags", "enableflags"):  # fmt: skip
        setattr(spec.option, field, copy.copy(getattr(opt, field)))
    model = spec.compile()
    qpos, qvel = model.qpos0.copy(), np.zeros(model.nv)
    init = ecfg.init_state
    for j in range(model.njnt):
        adr, dof = int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j])
        if int(model.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_FREE):  # the configured root pose
            qpos[adr : adr + 3], qpos[adr + 3 : adr + 7] = init.pos, init.rot
        elif model.joint(j).name in entity.joint_names:
            k = entity.joint_names.index(model.joint(j).name)
            qpos[adr], qvel[dof] = entity.default_joint_pos_list[k], entity.default_joint_vel_list[k]
    spec.add_key(name="init", qpos=qpos.tolist(), qvel=qvel.tolist())
    return spec.to_xml()
