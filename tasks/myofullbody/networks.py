"""An rsl-rl model with LayerNorm: the actor and critic of Table 13 (5 x 1024, SiLU, LayerNorm eps 1e-5).

rsl-rl 5.5 builds its networks from ``class_name`` in the agent config (``resolve_callable``) and offers
SiLU (its ``"swish"``) but no normalisation layers, so :class:`LayerNormMLPModel` is its ``MLPModel``
with every hidden layer ``Linear -> LayerNorm -> activation`` (MuscleMimic's order). The rest, the
observation normaliser, the output distribution and the ONNX / JIT export wrappers, is rsl-rl's: they
copy ``self.mlp`` whatever its layers.
"""

from __future__ import annotations

from rsl_rl.models import MLPModel
from rsl_rl.utils import get_param, resolve_nn_activation
from tensordict import TensorDict
from torch import nn


class LayerNormMLP(nn.Sequential):
    """``[Linear, LayerNorm, activation] x len(hidden_dims)``, then a linear output layer."""

    def __init__(self, input_dim: int, output_dim: int, hidden_dims: list[int] | tuple[int, ...],
                 activation: str = "silu", eps: float = 1e-5):
        layers: list[nn.Module] = []
        width = input_dim
        for hidden in hidden_dims:
            layers += [nn.Linear(width, hidden), nn.LayerNorm(hidden, eps=eps), resolve_nn_activation(activation)]
            width = hidden
        layers.append(nn.Linear(width, output_dim))
        super().__init__(*layers)

    def init_weights(self, scales: float | tuple[float, ...]) -> None:
        """Orthogonal weights (gain ``scales``, per linear layer), zero biases, as rsl-rl's ``MLP``."""
        linear = [m for m in self if isinstance(m, nn.Linear)]
        for idx, module in enumerate(linear):
            nn.init.orthogonal_(module.weight, gain=get_param(scales, idx))
            nn.init.zeros_(module.bias)


class LayerNormMLPModel(MLPModel):
    """rsl-rl's ``MLPModel`` over a :class:`LayerNormMLP`; ``layer_norm_eps`` is LayerNorm's epsilon.

    ``activation`` takes rsl-rl's names; ``"silu"`` is accepted for its ``"swish"``.
    """

    def __init__(self, obs: TensorDict, obs_groups: dict[str, list[str]], obs_set: str, output_dim: int,
                 hidden_dims: tuple[int, ...] | list[int] = (1024,) * 5, activation: str = "silu",
                 obs_normalization: bool = False, distribution_cfg: dict | None = None, layer_norm_eps: float = 1e-5):
        activation = "swish" if activation.lower() == "silu" else activation
        # the parent builds a plain MLP; its output width (the distribution's input) is kept for ours
        super().__init__(obs, obs_groups, obs_set, output_dim, (8,), activation, obs_normalization, distribution_cfg)
        self.mlp = LayerNormMLP(self._get_latent_dim(), self.mlp[-1].out_features, hidden_dims, activation, layer_norm_eps)
        if self.distribution is not None:
            self.distribution.init_mlp_weights(self.mlp)
