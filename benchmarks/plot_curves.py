"""Learning curves of training runs: mean return and episode length against env steps, one PNG.

    python benchmarks/plot_curves.py docs/img/sac_vs_meansac_g1.png SAC=RUN_DIR MeanSAC=RUN_DIR \
        [--title "..."] [--smooth 20] [--json curves.json]

``RUN_DIR`` is a run folder of ``locomimic-train``: its ``metrics.jsonl`` (one row per logged
iteration: the mean return and length of the episodes that ended in it, seconds since the start of
training), ``config.yaml`` (env steps per iteration: PPO's ``num_steps_per_env``, SAC's
``num_steps_per_iteration``, one for TD-MPC2; the task's name) and ``env_config.yaml`` (the run's own
episode limit, drawn on the length panel and labelled: one line when the runs share it, one per run in
its colour when not). Without ``--title`` the figure is titled with the runs' tasks. The table printed
(and written with ``--json``) gives, per run, the last return and episode length and the first env step
and second at which the mean episode length reached 95 % of that run's episode limit. ``--smooth N``
averages each point with the ``N - 1`` before it, weighted by the episodes each one ended (few end
in one iteration at a handful of envs); the table reads the smoothed curves.
"""

from __future__ import annotations

import argparse
import json
import math
from itertools import accumulate
from pathlib import Path

import yaml

FULL_LENGTH = 0.95  # "full-length episodes": mean length at 95 % of the limit


def _read_yaml(path: Path) -> dict:
    if not path.is_file():
        raise SystemExit(f"{path}: missing (expected a locomimic-train run folder)")
    return yaml.safe_load(path.read_text())


def load_run(run_dir: Path) -> dict:
    """``{"env_steps", "return", "length", "episodes", "wall_s"}`` of one run (lists, same length), its
    ``"max_length"`` (episode limit in env steps, from its ``env_config.yaml``) and ``"task"`` (or None)."""
    cfg = _read_yaml(run_dir / "config.yaml")
    env = _read_yaml(run_dir / "env_config.yaml")
    num_envs = int(env["scene"]["num_envs"])
    max_length = math.ceil(env["episode_length_s"] / (env["sim"]["timestep"] * env["decimation"]))  # as the env
    jsonl = run_dir / "metrics.jsonl"
    if not jsonl.is_file():
        raise SystemExit(f"{run_dir}: no metrics.jsonl (expected a locomimic-train run folder)")
    rows = [json.loads(line) for line in jsonl.read_text().splitlines() if line.strip()]
    # a run resumed from an older checkpoint logs its lost iterations again: the later rows count
    rows = sorted({r["iteration"]: r for r in rows}.values(), key=lambda r: r["iteration"])
    rows = [r for r in rows if "episode/return" in r]  # iterations in which some episode ended
    agent = cfg["agent"]
    steps_per_it = num_envs * int(agent.get("num_steps_per_env") or agent.get("num_steps_per_iteration") or 1)
    return {
        "env_steps": [r["iteration"] * steps_per_it for r in rows],
        "return": [r["episode/return"] for r in rows],
        "length": [r["episode/length"] for r in rows],
        "episodes": [r.get("episode/count", 1.0) for r in rows],
        "wall_s": [r["time_s"] for r in rows] if all("time_s" in r for r in rows) else None,
        "max_length": max_length,
        "task": cfg.get("task"),
    }


def smooth(run: dict, window: int) -> dict:
    """``run`` with return and length averaged over ``window`` points, weighted by their episodes."""
    if window <= 1:
        return run
    out = dict(run)
    episodes = [0.0, *accumulate(run["episodes"])]
    for key in ("return", "length"):
        total = [0.0, *accumulate(v * c for v, c in zip(run[key], run["episodes"]))]
        out[key] = [(total[k + 1] - total[max(0, k + 1 - window)]) / (episodes[k + 1] - episodes[max(0, k + 1 - window)])
                    for k in range(len(run[key]))]
    return out


def summarize(run: dict) -> dict:
    """Last return / length, and when the episodes first reached full length."""
    first = next((k for k, v in enumerate(run["length"]) if v >= FULL_LENGTH * run["max_length"]), None)
    return {
        "env_steps": run["env_steps"][-1] if run["env_steps"] else 0,
        "final_return": run["return"][-1] if run["return"] else None,
        "final_length": run["length"][-1] if run["length"] else None,
        "max_length": run["max_length"],
        "full_length_env_steps": None if first is None else run["env_steps"][first],
        "full_length_wall_s": None if first is None or run["wall_s"] is None else run["wall_s"][first],
    }


def plot(runs: dict[str, dict], title: str = ""):
    """The figure: return and episode length against env steps, one line per run, each run's episode
    limit on the length panel; titled ``title``, or with the runs' tasks when it is empty."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import EngFormatter

    fig, (ax_ret, ax_len) = plt.subplots(1, 2, figsize=(11, 4))
    colours = {}
    for label, run in runs.items():
        ax_ret.plot(run["env_steps"], run["return"], label=label)
        (line,) = ax_len.plot(run["env_steps"], run["length"], label=label)
        colours[label] = line.get_color()
    for ax, name in ((ax_ret, "mean episode return"), (ax_len, "mean episode length [steps]")):
        ax.set_xlabel("env steps")
        ax.xaxis.set_major_formatter(EngFormatter(sep=""))  # 200k, 1.5M
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    limits = {run["max_length"] for run in runs.values()}
    if len(limits) == 1:
        (limit,) = limits
        ax_len.axhline(limit, color="grey", ls=":", lw=1, label=f"episode limit ({limit} steps)")
    else:  # runs of different tasks or episode lengths: each its own limit, in its colour
        for label, run in runs.items():
            ax_len.axhline(run["max_length"], color=colours[label], ls=":", lw=1,
                           label=f"{label}: episode limit ({run['max_length']} steps)")
    ax_ret.legend()
    ax_len.legend(fontsize=8)
    tasks = list(dict.fromkeys(run["task"] for run in runs.values() if run.get("task")))
    fig.suptitle(title or f"{', '.join(tasks) or 'Training runs'}: mean episode return and length over training")
    fig.tight_layout()
    return fig


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("output", type=Path, help="PNG to write")
    parser.add_argument("runs", nargs="+", help="LABEL=RUN_DIR")
    parser.add_argument("--title", default="", help="figure title (default: the runs' tasks)")
    parser.add_argument("--smooth", type=int, default=1, metavar="N",
                        help="average each point with the N - 1 before it (default 1: as logged)")
    parser.add_argument("--json", type=Path, help="also write the summary table as JSON")
    args = parser.parse_args(argv)
    if args.smooth < 1:
        raise SystemExit(f"--smooth {args.smooth}: expected a window of at least 1 point")

    runs = {}
    for spec in args.runs:
        label, sep, path = spec.partition("=")
        if not sep:
            raise SystemExit(f"{spec!r}: expected LABEL=RUN_DIR")
        runs[label] = smooth(load_run(Path(path)), args.smooth)

    fig = plot(runs, args.title)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.output, dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)

    table = {label: summarize(run) for label, run in runs.items()}
    columns = (  # key, title, width, format
        ("env_steps", "env steps", 14, ","), ("final_return", "return", 10, ".2f"), ("final_length", "ep len", 9, ".1f"),
        ("full_length_env_steps", "full length at", 16, ","), ("full_length_wall_s", "wall [s]", 10, ".0f"),
    )
    print(f"{'run':<16}" + "".join(f"{title:>{width}}" for _, title, width, _ in columns))
    for label, row in table.items():
        cells = ("-" if row[key] is None else format(row[key], fmt) for key, _, _, fmt in columns)
        print(f"{label:<16}" + "".join(f"{cell:>{width}}" for cell, (_, _, width, _) in zip(cells, columns)))
    print(f"wrote {args.output}")
    if args.json:
        args.json.write_text(json.dumps(table, indent=2))


if __name__ == "__main__":
    main()
