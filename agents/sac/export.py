"""ONNX export of the deployable SAC policy: normaliser + actor mean + tanh, checked against onnxruntime."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import torch
from torch import nn

from locomimic.agents.sac.networks import Actor


class DeterministicPolicy(nn.Module):
    """``obs [B, D] -> actions [B, A] = tanh(mean(normalize(obs)))``; a frozen CPU copy for export."""

    def __init__(self, normalizer: nn.Module, actor: Actor):
        super().__init__()
        self.normalizer = copy.deepcopy(normalizer).cpu()
        self.actor = copy.deepcopy(actor).cpu()
        self.eval()

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.actor.deterministic(self.normalizer(obs))


def check_onnx_parity(path: str | Path, module: nn.Module, obs: torch.Tensor) -> float:
    """Largest absolute difference between onnxruntime on ``path`` and ``module`` on ``obs`` (CPU)."""
    import onnxruntime as ort

    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    (onnx_out,) = session.run(["actions"], {"obs": obs.cpu().numpy().astype(np.float32)})
    with torch.no_grad():
        torch_out = module(obs.cpu()).numpy()
    return float(np.abs(onnx_out - torch_out).max())


def export_policy_onnx(policy: DeterministicPolicy, obs_dim: int, path: str | Path, atol: float = 1e-5) -> float:
    """Write ``policy`` to ``path`` (input ``obs [batch, obs_dim]``, output ``actions``), verify it with
    onnxruntime on random observations and return the max error; raises if it exceeds ``atol``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    example = torch.randn(4, obs_dim)
    torch.onnx.export(
        policy,
        (example,),
        str(path),
        input_names=["obs"],
        output_names=["actions"],
        dynamic_shapes=({0: torch.export.Dim("batch")},),
        dynamo=True,
        external_data=False,
        verbose=False,
    )
    # Wide-ranged inputs also exercise the normaliser and the tanh's saturated ends.
    probe = torch.randn(64, obs_dim, generator=torch.Generator().manual_seed(0)) * 3.0
    error = check_onnx_parity(path, policy, probe)
    if error > atol:
        raise RuntimeError(f"ONNX export {path}: onnxruntime differs from torch by {error:.3g} (> {atol:g})")
    return error
