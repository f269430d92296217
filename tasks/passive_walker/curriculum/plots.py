"""Figures of the passive walker: the gait of a rollout (a :func:`~locomimic.tasks.passive_walker.expert.rollout_expert`
log), behaviour-cloning curves and PPO evaluation curves."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from locomimic.robots.passive_walker import OBS_NAMES  # noqa: E402

_HIP_VEL = OBS_NAMES.index("hip_vel")


def plot_gait(log: dict[str, np.ndarray], out_png: str | Path, window_s: float = 2.0, who: str = "FSM expert") -> Path:
    """Save a 2 x 3 gait figure of the last ``window_s`` seconds of ``log`` to ``out_png``.

    Panels: hip angle and leg pitches; knee extensions with their targets; torso pitch and forward
    speed; foot heights with stance shading; the centre-of-mass path in the sagittal plane; the hip
    phase portrait (a closed loop per gait cycle when the gait is periodic).
    """
    t = log["t"]
    w = t >= t[-1] - window_s
    tw = t[w]
    fig, ax = plt.subplots(2, 3, figsize=(15, 8), constrained_layout=True)
    legs = ("left", "right")

    a = ax[0, 0]
    a.plot(tw, log["hip"][w], "k", label="hip angle")
    for i, leg in enumerate(legs):
        a.plot(tw, log["leg_pitch"][w, i], label=f"{leg} leg pitch")
    a.plot(tw, log["actions"][w, 0], "k:", lw=1, label="hip target")
    a.set(title="Hip and leg pitch", xlabel="t [s]", ylabel="rad")
    a.legend(fontsize=8)

    a = ax[0, 1]
    for i, leg in enumerate(legs):
        (line,) = a.plot(tw, log["knees"][w, i], label=f"{leg} knee")
        a.plot(tw, log["actions"][w, 1 + i], ":", color=line.get_color(), lw=1, label=f"{leg} target")
    a.set(title="Knee extension (negative = retracted)", xlabel="t [s]", ylabel="m")
    a.legend(fontsize=8)

    a = ax[0, 2]
    a.plot(tw, log["pitch"][w], "C0", label="torso pitch")
    a.set(title="Torso pitch and forward speed", xlabel="t [s]", ylabel="torso pitch [rad]")
    b = a.twinx()
    b.plot(tw, log["x_vel"][w], "C3", label="forward speed")
    b.set_ylabel("x velocity [m/s]", color="C3")
    a.legend(handles=a.get_lines() + b.get_lines(), fontsize=8)

    a = ax[1, 0]
    for i, leg in enumerate(legs):
        (line,) = a.plot(tw, log["foot_height"][w, i], label=f"{leg} foot")
        a.fill_between(tw, 0, 1, where=log["foot_contact"][w, i], color=line.get_color(), alpha=0.12,
                       transform=a.get_xaxis_transform(), step="mid")  # fmt: skip
    a.set(title="Foot height (shaded: on the ground)", xlabel="t [s]", ylabel="m")
    a.legend(fontsize=8)

    a = ax[1, 1]
    a.plot(log["com"][w, 0], log["com"][w, 1], "k")
    a.set(title="Centre-of-mass path (sagittal plane)", xlabel="x [m]", ylabel="z [m]")

    a = ax[1, 2]
    a.plot(log["hip"][w], log["obs"][w, _HIP_VEL], "k", lw=1)
    a.set(title="Hip phase portrait", xlabel="hip angle [rad]", ylabel="hip velocity [rad/s]")

    dist, dur = log["x"][-1] - log["x"][0], t[-1] - t[0]
    fig.suptitle(
        f"{who}: {dist:.1f} m in {dur:.1f} s ({dist / max(dur, 1e-9):.2f} m/s), "
        f"{int(log['steps'])} steps, {'fell' if log['fell'] else 'no fall'}; last {window_s:g} s shown"
    )
    return save_figure(fig, out_png)


def plot_bc_curves(curves: dict[str, dict[str, list[float]]], out_png: str | Path) -> Path:
    """Training loss (each variant's own loss) and held-out MSE per epoch, one line per BC variant.

    ``curves``: ``{loss name: {"train_loss": [...], "heldout_mse": [...]}}`` (held-out from epoch 0).
    """
    fig, ax = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    for name, c in curves.items():
        ax[0].plot(np.arange(1, len(c["train_loss"]) + 1), c["train_loss"], label=name)
        ax[1].plot(np.arange(len(c["heldout_mse"])), c["heldout_mse"], label=name)
    ax[0].set(title="Training loss (own loss)", xlabel="epoch", ylabel="training loss (the variant's own)", yscale="log")
    ax[1].set(title="Held-out MSE", xlabel="epoch", ylabel="held-out MSE (mean of hip rad², knee m²)", yscale="log")
    for a in ax:
        a.legend(fontsize=8)
        a.grid(alpha=0.3)
    return save_figure(fig, out_png)


def plot_ppo_curves(runs: dict[str, list[tuple[float, float, float]]], out_png: str | Path) -> Path:
    """Ride-along evaluations of PPO runs: progress per step and fall fraction versus env steps.

    ``runs``: ``{label: [(env_steps, progress_per_step, fall_fraction), ...]}``.
    """
    fig, ax = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    for label, points in runs.items():
        if not points:
            continue
        steps, progress, falls = (np.asarray(v) for v in zip(*points))
        ax[0].plot(steps, progress, "o-", label=label)
        ax[1].plot(steps, falls, "o-", label=label)
    ax[0].set(title="Deterministic evaluation: progress per step", xlabel="env steps", ylabel="m / step")
    ax[1].set(title="Deterministic evaluation: episodes that fell", xlabel="env steps", ylabel="fraction", ylim=(-0.05, 1.05))
    for a in ax:
        a.legend(fontsize=8)
        a.grid(alpha=0.3)
    return save_figure(fig, out_png)


def save_figure(fig, out_png: str | Path) -> Path:
    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
