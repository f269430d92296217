"""Behaviour cloning of the walker expert: the loss variants, held-out improvement, the saved policy."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from rsl_rl.modules import MLP, EmpiricalNormalization

import locomimic
from locomimic.tasks.passive_walker.curriculum.bc import HUBER_DELTA, LOSSES, BcCfg, BcPolicy, train_bc
from locomimic.tasks.passive_walker.curriculum.demos import Demos, collect


pytestmark = pytest.mark.usefixtures("single_thread")


@pytest.fixture(scope="module")
def demos() -> Demos:
    env = locomimic.make("PassiveWalker", num_envs=8)
    demos, _ = collect(env, 60, action_noise=(0.15, 0.05, 0.05))
    return demos


def test_each_loss_is_what_its_name_says():
    g = torch.Generator().manual_seed(0)
    pred = torch.randn(64, 3, generator=g) * 0.2
    target = torch.randn(64, 3, generator=g) * 0.2
    torch.testing.assert_close(LOSSES["mse"](pred, target), F.mse_loss(pred, target))
    torch.testing.assert_close(LOSSES["l1"](pred, target), F.l1_loss(pred, target))
    torch.testing.assert_close(LOSSES["huber"](pred, target), F.huber_loss(pred, target, delta=HUBER_DELTA))
    torch.testing.assert_close(LOSSES["mse+l1"](pred, target), 0.5 * (F.mse_loss(pred, target) + F.l1_loss(pred, target)))
    # Huber: quadratic below delta, linear above
    small, large = torch.tensor([0.01]), torch.tensor([1.0])
    zero = torch.zeros(1)
    assert float(LOSSES["huber"](small, zero)) == pytest.approx(0.5 * 0.01**2)
    assert float(LOSSES["huber"](large, zero)) == pytest.approx(HUBER_DELTA * (1.0 - 0.5 * HUBER_DELTA))


def test_policy_has_the_rsl_rl_actor_layout_and_about_ten_thousand_parameters():
    policy = BcPolicy(11, 3, (96, 96), "elu")
    assert isinstance(policy.mlp, MLP) and isinstance(policy.obs_normalizer, EmpiricalNormalization)
    assert 9_000 < policy.num_parameters() < 12_000
    assert {k.split(".")[0] for k in policy.state_dict()} == {"obs_normalizer", "mlp"}


@pytest.mark.parametrize("loss", sorted(LOSSES))
def test_bc_reduces_the_heldout_loss(demos, loss):
    train, held = demos.split(0.25, seed=0)
    result = train_bc(train, held, loss, BcCfg(epochs=4, batch_size=64))
    assert len(result.heldout_mse) == 5 and len(result.train_loss) == 4
    assert result.heldout_mse[-1] < 0.5 * result.heldout_mse[0], result.heldout_mse
    assert result.train_loss[-1] < result.train_loss[0]


def test_normaliser_is_fitted_to_the_training_demos_and_frozen(demos):
    train, held = demos.split(0.25, seed=0)
    policy = train_bc(train, held, "mse", BcCfg(epochs=1, batch_size=64)).policy
    torch.testing.assert_close(policy.obs_normalizer.mean, torch.as_tensor(train.obs.mean(0)), atol=1e-5, rtol=1e-4)
    torch.testing.assert_close(policy.obs_normalizer.std, torch.as_tensor(train.obs.std(0)), atol=1e-4, rtol=1e-3)
    before = policy.obs_normalizer.mean
    policy.obs_normalizer.update(torch.randn(10, 11) * 100)  # eval mode: no further learning
    torch.testing.assert_close(policy.obs_normalizer.mean, before)


def test_saved_policy_reloads_to_the_same_actions(demos, tmp_path):
    train, held = demos.split(0.25, seed=0)
    policy = train_bc(train, held, "huber", BcCfg(epochs=1, batch_size=64, hidden_dims=(32, 32))).policy
    path = policy.save(tmp_path / "bc.pt", loss="huber")
    again = BcPolicy.load(path)
    obs = torch.as_tensor(held.obs[:16])
    torch.testing.assert_close(again(obs), policy(obs))
    assert again.arch["hidden_dims"] == [32, 32]


def test_unknown_loss_and_bad_split_are_reported():
    with pytest.raises(ValueError, match="BC loss"):
        train_bc(None, None, "hinge")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="heldout_fraction"):
        BcCfg(heldout_fraction=1.0)


def test_demo_split_keeps_whole_worlds_apart(demos):
    train, held = demos.split(0.25, seed=1)
    assert len(np.unique(held.world)) == 2 and not set(train.world) & set(held.world)
