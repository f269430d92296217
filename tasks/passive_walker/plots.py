"""Gait figure of a passive-walker rollout (a :func:`~locomimic.tasks.passive_walker.expert.rollout_expert` log)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from locomimic.robots.passive_walker import OBS_NAMES  # noqa: E402

_HIP_VEL = OBS_NAMES.index("hip_vel")


def plot_gait(log: dict[str, np.ndarray], out_png: str | Path, window_s: float = 2.0) -> Path:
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
        f"FSM expert: {dist:.1f} m in {dur:.1f} s ({dist / max(dur, 1e-9):.2f} m/s), "
        f"{int(log['steps'])} steps, {'fell' if log['fell'] else 'no fall'}; last {window_s:g} s shown"
    )
    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
