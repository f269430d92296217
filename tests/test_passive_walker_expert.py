"""The passive-walker FSM expert: it walks on plain MuJoCo, its transitions, and batching."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from locomimic.tasks.passive_walker.expert import (
    FALL_HEIGHT,
    FALL_PITCH,
    LEFT,
    RIGHT,
    WalkerExpert,
    WalkerExpertCfg,
    WalkerState,
    rollout_expert,
)


def make_state(pitch, contact, device="cpu") -> WalkerState:
    return WalkerState(
        leg_pitch=torch.tensor(pitch, dtype=torch.float32, device=device).reshape(-1, 2),
        foot_contact=torch.tensor(contact, dtype=torch.bool, device=device).reshape(-1, 2),
    )


@pytest.mark.parametrize("slope_deg, seed", [(11.46, 0), (10.0, 1), (14.0, 2)])
def test_expert_walks_ten_seconds(slope_deg, seed):
    log = rollout_expert(10.0, seed, slope_rad=np.deg2rad(slope_deg))
    assert not log["fell"]
    assert log["t"][-1] == pytest.approx(10.0, abs=0.01)
    assert log["z"].min() > FALL_HEIGHT and np.abs(log["pitch"]).max() < FALL_PITCH
    speed = (log["x"][-1] - log["x"][0]) / log["t"][-1]
    assert speed > 1.0
    assert log["steps"] >= 10
    # the recorded actions are the expert's targets (the original once stored zeros)
    assert set(np.round(log["actions"][:, 0], 6)) == {-0.5, 0.5}
    assert set(np.round(log["actions"][:, 1:], 6).ravel()) == {-0.25, 0.0}


def test_hip_target_switches_on_touchdown_only():
    expert = WalkerExpert(1)
    assert expert(make_state([0.1, 0.2], [True, False]))[0, 0] == 0.5  # right swings, in the air
    # right foot down but the left (stance) foot still ahead of the hip: no switch
    assert expert(make_state([0.1, 0.3], [True, True]))[0, 0] == 0.5
    # right foot down with the stance foot behind: the left leg swings now
    assert expert(make_state([-0.2, 0.3], [True, True]))[0, 0] == -0.5
    assert expert.swing_leg.item() == LEFT
    # the left foot in the air leaves it so
    assert expert(make_state([-0.1, 0.2], [False, True]))[0, 0] == -0.5


def test_swing_knee_retracts_and_re_extends():
    expert = WalkerExpert(1)
    # touchdown of the right foot hands the swing to the left leg, which retracts (pitch < 0)
    target = expert(make_state([-0.2, 0.3], [True, True]))[0]
    assert target.tolist() == [-0.5, -0.25, 0.0]
    assert expert(make_state([0.05, 0.1], [False, True]))[0, 1] == -0.25  # between 0 and 0.1: held
    assert expert(make_state([0.15, 0.0], [False, True]))[0, 1] == 0.0  # past 0.1 rad: extended


def test_batched_call_is_per_env(device):
    states = [
        ([-0.2, 0.3], [True, True]),  # switches to left swing, left knee retracts
        ([0.1, 0.2], [True, False]),  # right swinging in the air: hold
        ([0.1, -0.3], [True, False]),  # right swing leg behind and left foot down: right knee retracts
        ([0.3, 0.3], [True, True]),  # both feet down, stance foot ahead of the hip: no switch
    ]
    batched = WalkerExpert(len(states), device)
    out = batched(make_state([s[0] for s in states], [s[1] for s in states], device))
    assert out.shape == (4, 3) and out.device.type == torch.device(device).type
    for i, (pitch, contact) in enumerate(states):
        single = WalkerExpert(1)(make_state(pitch, contact))
        assert out[i].cpu().tolist() == single[0].tolist(), i
    assert out[:, 0].cpu().tolist() == [-0.5, 0.5, 0.5, 0.5]
    assert out[:, 1:].cpu().tolist() == [[-0.25, 0.0], [0.0, 0.0], [0.0, -0.25], [0.0, 0.0]]


def test_reset_restores_only_the_given_envs():
    expert = WalkerExpert(3)
    expert(make_state([[-0.2, 0.3]] * 3, [[True, True]] * 3))
    assert expert.swing_leg.tolist() == [LEFT] * 3
    expert.reset(torch.tensor([1]))
    assert expert.swing_leg.tolist() == [LEFT, RIGHT, LEFT]
    assert expert.knee_target[1].tolist() == [0.0, 0.0] and expert.knee_target[0, LEFT] == -0.25


def test_config_errors_name_the_field():
    with pytest.raises(ValueError, match="hip_amplitude"):
        WalkerExpertCfg(hip_amplitude=0.7)
    with pytest.raises(ValueError, match="knee_retract"):
        WalkerExpertCfg(knee_retract=0.1)
