"""``agent.demos``: the demonstrations of an off-policy runner and their schedules (:mod:`locomimic.rl.demo_mixing`).

Kept apart from the mixing code so that a runner's config, imported when its agent registers, imports no torch.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from locomimic.utils.config import ConfigError, DictConfigMixin
from locomimic.utils.validation import check_rules


@dataclass(kw_only=True)
class DemosCfg(DictConfigMixin):
    source: str = ""
    """A demonstrations file (``.npz``, :meth:`~locomimic.rl.demos.Demonstrations.save`), an exported policy
    (``.onnx``) or a ``locomimic-train`` run folder, the last two rolled out in the training env before
    training starts; empty: no demonstrations (every other field is then unused)."""
    task: str = ""
    """Task name a demonstrations file must record; empty: its env config class is compared with the env's."""
    num_transitions: int = 0
    """Transitions used: the first ones of a file (0: all) or those a policy rolls out (then required),
    rounded up to whole steps of all worlds."""
    obs_group: str = "policy"
    """Observation group an ONNX policy source reads."""
    action_noise: float = 0.0
    """Std of the Gaussian noise on a policy source's executed actions (the executed action is recorded)."""
    prefill: bool = True
    """Write the demonstrations into the replay buffer before the first collection."""
    batch_fraction: float = 0.25
    """Share of each batch drawn from the demonstrations at update 0; the rest comes from the replay buffer."""
    fraction_updates: int = 10_000
    """Gradient updates over which that share anneals to ``batch_fraction_end``."""
    batch_fraction_end: float = 0.0
    """Share of each batch drawn from the demonstrations from update ``fraction_updates`` on (DDPGfD keeps
    its demonstrations in every batch for good); 0: none once annealed."""
    fraction_schedule: Literal["linear", "exponential"] = "linear"
    """Shape of the share's annealing (:class:`~locomimic.rl.schedule.Anneal`)."""
    bc_coef: float = 0.0
    """beta at update 0: weight of ``MSE(deterministic action, demonstrated action)`` in the actor's loss
    (SAC, MeanSAC) or the policy prior's (TD-MPC2); 0: no behaviour-cloning term."""
    bc_updates: int = 10_000
    """Gradient updates over which beta anneals to 0."""
    bc_schedule: Literal["linear", "exponential"] = "linear"
    """Shape of beta's annealing."""
    pretrain_updates: int = 0
    """TD-MPC2: updates of the world model and prior on the demonstrations alone before the first env
    step (beta at its update-0 value); SAC and MeanSAC refuse a nonzero value."""

    def __post_init__(self) -> None:
        check_rules(self, {
            "num_transitions >= 0": self.num_transitions >= 0,
            "action_noise >= 0": self.action_noise >= 0,
            "0 <= batch_fraction <= 1": 0 <= self.batch_fraction <= 1,
            "0 <= batch_fraction_end <= batch_fraction": 0 <= self.batch_fraction_end <= self.batch_fraction,
            "fraction_updates >= 0": self.fraction_updates >= 0,
            "bc_coef >= 0": self.bc_coef >= 0,
            "bc_updates >= 0": self.bc_updates >= 0,
            "pretrain_updates >= 0": self.pretrain_updates >= 0,
            "fraction_schedule 'linear' or 'exponential'": self.fraction_schedule in ("linear", "exponential"),
            "bc_schedule 'linear' or 'exponential'": self.bc_schedule in ("linear", "exponential"),
        }, "agent.demos")  # fmt: skip
        if not self.source and (self.bc_coef > 0 or self.pretrain_updates > 0):
            raise ConfigError("demos: bc_coef and pretrain_updates need demonstrations: set demos.source")

    @property
    def enabled(self) -> bool:
        return bool(self.source)

    @staticmethod
    def coerce(value: DemosCfg | dict | None) -> DemosCfg:
        """A runner config's ``demos`` field from YAML (a dict), a config or None."""
        if isinstance(value, DemosCfg):
            return value
        return DemosCfg.from_dict(dict(value or {}))
