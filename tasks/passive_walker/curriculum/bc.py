"""Behaviour cloning of the FSM expert: an MLP from the 11-D observation to the 3 joint targets.

The policy is built from the same modules as rsl-rl's ``MLPModel`` actor (``obs_normalizer``: an
``EmpiricalNormalization`` z-scoring the observation; ``mlp``: ``rsl_rl.modules.MLP``), so its
state dict loads straight into the PPO actor (:meth:`ImitationPpoRunner.load_bc`). The
normaliser's statistics are fitted once on the training demos and then frozen.

Losses (``LOSSES``): ``mse``, ``huber`` (delta ``HUBER_DELTA``: the errors that matter here are
centimetres and tenths of a radian, so torch's default delta of 1 would make it half the MSE),
``l1``, and ``mse+l1``, the average of the two.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import torch
import torch.nn.functional as F
from rsl_rl.modules import MLP, EmpiricalNormalization
from torch import nn

from locomimic.rl import load_checkpoint, save_checkpoint
from locomimic.tasks.passive_walker.curriculum.demos import Demos
from locomimic.utils.progress import track

HUBER_DELTA = 0.05
"""Huber threshold [rad / m]: quadratic below, linear above."""

LOSSES: dict[str, Callable[[torch.Tensor, torch.Tensor], torch.Tensor]] = {
    "mse": F.mse_loss,
    "huber": lambda pred, target: F.huber_loss(pred, target, delta=HUBER_DELTA),
    "l1": F.l1_loss,
    "mse+l1": lambda pred, target: 0.5 * (F.mse_loss(pred, target) + F.l1_loss(pred, target)),
}


@dataclass(kw_only=True)
class BcCfg:
    hidden_dims: tuple[int, ...] = (96, 96)
    """Hidden layers of the MLP; (96, 96) on 11 -> 3 is 10.8 k parameters. Must match the PPO actor's."""
    activation: str = "elu"
    """rsl-rl activation name; must match the PPO actor's."""
    epochs: int = 30
    """Passes over the training demos."""
    batch_size: int = 256
    """Pairs per Adam step."""
    learning_rate: float = 1e-3
    """Adam step size, decayed by cosine to 0 over the epochs."""
    heldout_fraction: float = 0.2
    """Fraction of the demo worlds (whole trajectories) kept out of training."""
    seed: int = 0
    """Seed of the split, the initial weights and the batches."""

    def __post_init__(self) -> None:
        if not 0.0 < self.heldout_fraction < 1.0:
            raise ValueError(f"BcCfg.heldout_fraction: expected in (0, 1), got {self.heldout_fraction}")


class BcPolicy(nn.Module):
    """``obs [B, 11] -> actions [B, 3]``: z-score, then the MLP (rsl-rl ``MLPModel`` layout)."""

    def __init__(self, obs_dim: int, action_dim: int, hidden_dims=(96, 96), activation: str = "elu"):
        super().__init__()
        self.obs_normalizer = EmpiricalNormalization(obs_dim)
        self.mlp = MLP(obs_dim, action_dim, list(hidden_dims), activation)
        self.arch = {"obs_dim": obs_dim, "action_dim": action_dim, "hidden_dims": list(hidden_dims), "activation": activation}

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.mlp(self.obs_normalizer(obs))

    def act(self, obs) -> torch.Tensor:
        """Actions from the env's observation TensorDict (its ``policy`` group)."""
        with torch.inference_mode():
            return self(obs["policy"])

    def num_parameters(self) -> int:
        return sum(p.numel() for p in self.mlp.parameters())

    def save(self, path: str | Path, **meta) -> Path:
        return save_checkpoint({"arch": self.arch, "state_dict": self.state_dict(), **meta}, path)

    @staticmethod
    def load(path: str | Path, device: str | torch.device = "cpu") -> BcPolicy:
        state = load_checkpoint(path, map_location=device)
        policy = BcPolicy(**state["arch"])
        policy.load_state_dict(state["state_dict"])
        return policy.to(device).eval()


@dataclass
class BcResult:
    loss: str
    policy: BcPolicy
    train_loss: list[float] = field(default_factory=list)
    """Mean training loss (of the variant's own loss) per epoch."""
    heldout_mse: list[float] = field(default_factory=list)
    """Held-out MSE per epoch (epoch 0: before training)."""
    train_s: float = 0.0


def heldout_mse(policy: BcPolicy, demos: Demos) -> float:
    with torch.inference_mode():
        pred = policy(torch.as_tensor(demos.obs))
        return float(F.mse_loss(pred, torch.as_tensor(demos.actions)))


def train_bc(train: Demos, heldout: Demos, loss: str, cfg: BcCfg | None = None) -> BcResult:
    """Fit a :class:`BcPolicy` on ``train`` with loss ``loss``; track the held-out MSE per epoch."""
    cfg = cfg or BcCfg()
    if loss not in LOSSES:
        raise ValueError(f"BC loss {loss!r}: expected one of {sorted(LOSSES)}")
    loss_fn = LOSSES[loss]
    torch.manual_seed(cfg.seed)
    obs, actions = torch.as_tensor(train.obs), torch.as_tensor(train.actions)
    policy = BcPolicy(obs.shape[1], actions.shape[1], cfg.hidden_dims, cfg.activation)
    policy.obs_normalizer.update(obs)  # first update from count 0: the exact mean and variance
    policy.obs_normalizer.eval()
    opt = torch.optim.Adam(policy.mlp.parameters(), lr=cfg.learning_rate)
    steps_per_epoch = max(1, len(obs) // cfg.batch_size)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=cfg.epochs * steps_per_epoch)
    result = BcResult(loss, policy, heldout_mse=[heldout_mse(policy, heldout)])
    t0 = time.perf_counter()
    for _ in track(range(cfg.epochs), f"BC ({loss})", unit="epoch"):
        perm = torch.randperm(len(obs))
        total = 0.0
        for i in range(steps_per_epoch):
            idx = perm[i * cfg.batch_size : (i + 1) * cfg.batch_size]
            value = loss_fn(policy(obs[idx]), actions[idx])
            opt.zero_grad()
            value.backward()
            opt.step()
            sched.step()
            total += float(value.detach())
        result.train_loss.append(total / steps_per_epoch)
        result.heldout_mse.append(heldout_mse(policy, heldout))
    result.train_s = time.perf_counter() - t0
    policy.eval()
    return result


def bc_cfg_dict(cfg: BcCfg) -> dict:
    return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(cfg).items()}


BC_COLUMNS = {
    "loss": "Loss", "heldout_mse": "Final held-out MSE", "progress_per_step": "Mean progress / step [m]",
    "falls": "Falls", "episode_s": "Mean episode [s]", "distance_m": "Distance [m]", "train_s": "Train [s]",
}  # fmt: skip


def compare_losses(demos: Demos, make_env, out_dir: str | Path, cfg: BcCfg | None = None,
                   losses: tuple[str, ...] = tuple(LOSSES), eval_worlds: int = 8, seed: int = 0) -> list[dict]:  # fmt: skip
    """Train one BC policy per loss, roll each out for one episode in ``eval_worlds`` worlds of one
    env (``make_env(num_envs)``), and write ``bc_<loss>.pt``, ``bc_table.md`` and ``bc_curves.png``.

    Returns the table rows (dicts with the ``BC_COLUMNS`` keys).
    """
    from locomimic.tasks.passive_walker.curriculum.evaluation import evaluate, markdown_table
    from locomimic.tasks.passive_walker.curriculum.plots import plot_bc_curves

    cfg = cfg or BcCfg()
    out = Path(out_dir)
    train, held = demos.split(cfg.heldout_fraction, cfg.seed)
    results = {loss: train_bc(train, held, loss, cfg) for loss in losses}
    for loss, r in results.items():
        r.policy.save(out / f"bc_{loss.replace('+', '_')}.pt", loss=loss, cfg=bc_cfg_dict(cfg))
    env = make_env(eval_worlds * len(losses))
    stats = evaluate(env, {k: r.policy.act for k, r in results.items()}, seed)
    rows = []
    for loss, r in results.items():
        s = stats[loss].summary()
        rows.append({"loss": loss, "heldout_mse": r.heldout_mse[-1], "train_s": round(r.train_s, 1), **s})
    params = next(iter(results.values())).policy.num_parameters()
    title = (f"BC on {len(train)} expert pairs ({len(held)} held out, whole worlds); {list(cfg.hidden_dims)} "
             f"{cfg.activation} MLP, {params} parameters; rollouts: {eval_worlds} worlds x "
             f"{env.max_episode_length_s:g} s each, deterministic\n\n")  # fmt: skip
    (out / "bc_table.md").write_text(title + markdown_table(rows, BC_COLUMNS))
    plot_bc_curves({k: {"train_loss": r.train_loss, "heldout_mse": r.heldout_mse} for k, r in results.items()},
                   out / "bc_curves.png")  # fmt: skip
    return rows
