"""One logger for every runner: TensorBoard by default, wandb as an option, a progress line per iteration."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Literal


class MetricLogger:
    """Writes scalars to TensorBoard or wandb and ``metrics.jsonl`` in the run folder (one row per call:
    ``iteration``, ``time_s`` of training, the metrics).

    ``time_s`` counts from this logger's start plus the time of the run before it: a runner stores
    :attr:`elapsed_s` in its checkpoints and calls :meth:`resume` on loading one, so a run resumed
    in another process (or on another machine) continues its wall-clock instead of restarting it.

    wandb honours ``WANDB_MODE=offline`` / ``mode="offline"``: runs log to disk without network.
    """

    def __init__(
        self,
        log_dir: str | Path | None,
        backend: Literal["tensorboard", "wandb", "none"] = "tensorboard",
        config: dict | None = None,
        project: str = "locomimic",
        run_name: str | None = None,
        wandb_mode: str | None = None,
    ):
        self.log_dir = Path(log_dir) if log_dir is not None else None
        self.backend = backend if log_dir is not None else "none"
        self._tb = None
        self._wandb = None
        self._jsonl = None
        self._t0 = time.time()
        self._before_s = 0.0  # training time of the run before this process (from its checkpoint)
        self._purge_step: int | None = None
        self._wandb_args = dict(project=project, name=run_name, config=config, mode=wandb_mode)

    def _open(self) -> None:
        """Open the files at the first row, so a run that fails to start leaves its folder as it was."""
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self._jsonl = open(self.log_dir / "metrics.jsonl", "a")
        if self.backend == "tensorboard":
            from torch.utils.tensorboard import SummaryWriter

            self._tb = SummaryWriter(log_dir=str(self.log_dir), purge_step=self._purge_step)
        elif self.backend == "wandb":
            import wandb

            args = self._wandb_args
            self._wandb = wandb.init(project=args["project"], name=args["name"] or self.log_dir.name,
                                     dir=str(self.log_dir), config=args["config"], mode=args["mode"], resume="allow")

    @property
    def elapsed_s(self) -> float:
        """Seconds of training of this run, earlier processes included."""
        return self._before_s + time.time() - self._t0

    def resume(self, iteration: int, elapsed_s: float) -> None:
        """Continue a run from its checkpoint at ``iteration``: its clock at ``elapsed_s``, and its logs
        without the rows the checkpoint does not cover (a run saved at 5 and killed at 7 would log 6 and 7
        twice): those move to ``metrics.dropped_after_<iteration>.jsonl``, and TensorBoard hides its
        events past ``iteration`` (``purge_step``). wandb keeps its rows (it cannot drop them)."""
        self._before_s, self._t0 = float(elapsed_s), time.time()
        self._purge_step = iteration + 1  # rows are logged at iteration index + 1
        if self.log_dir is not None:
            drop_rows_after(self.log_dir / "metrics.jsonl", iteration)

    def log(self, metrics: dict[str, float], step: int) -> None:
        if self.log_dir is not None and self._jsonl is None:
            self._open()
        if self._jsonl is not None:
            row = {"iteration": step, "time_s": round(self.elapsed_s, 3), **metrics}
            try:
                self._jsonl.write(json.dumps(row) + "\n")
                self._jsonl.flush()
            except OSError as e:  # a full disk mid-run: one line (the checkpoints written so far stay whole)
                from locomimic.utils.config import ConfigError

                raise ConfigError(f"cannot write {self.log_dir / 'metrics.jsonl'}: {e.strerror or e}") from None
        if self._tb is not None:
            for k, v in metrics.items():
                self._tb.add_scalar(k, v, step)
        if self._wandb is not None:
            self._wandb.log(metrics, step=step)

    def progress(self, it: int, total: int, metrics: dict[str, float], note: str | None = None) -> str:
        """A readable one-line summary; printed and returned.

        Besides speed, return and episode length it shows every ``loss/*`` metric (``loss critic 0.12``),
        the mean Q value (``q/mean``, or TD-MPC2's ``model/td_target``) and SAC's temperature
        (``policy/alpha``) when ``metrics`` has them; ``note`` (e.g. why there are no losses yet) ends the line.
        """
        parts = [f"it {it + 1:>5}/{total}"]
        for key, fmt in (
            ("perf/steps_per_s", "{:,.0f} steps/s"),
            ("episode/return", "return {:8.3f}"),
            ("episode/length", "ep len {:6.1f}"),
        ):
            if key in metrics:
                parts.append(fmt.format(metrics[key]))
        losses = [f"{key[len('loss/'):]} {value:.3g}" for key, value in metrics.items() if key.startswith("loss/")]
        if losses:
            parts.append("loss " + " ".join(losses))
        for key, fmt in (
            ("q/mean", "Q {:.3g}"),
            ("model/td_target", "TD target {:.3g}"),
            ("policy/alpha", "alpha {:.3g}"),
        ):
            if key in metrics:
                parts.append(fmt.format(metrics[key]))
        if metrics.get("sim/nan_resets"):  # worlds reset for a NaN state since the last line
            parts.append(f"nan resets {metrics['sim/nan_resets']:.0f}")
        clips = clip_progress(metrics)
        if clips:
            parts.append(clips)
        if note:
            parts.append(note)
        parts.append(f"{self.elapsed_s:6.0f}s")
        line = " | ".join(parts)
        print(line, flush=True)
        return line

    def close(self) -> None:
        if self._jsonl is not None:
            self._jsonl.close()
            self._jsonl = None
        if self._tb is not None:
            self._tb.close()
        if self._wandb is not None:
            self._wandb.finish()


def clip_progress(metrics: dict[str, float]) -> str | None:
    """The progress line's part for a motion dataset's ``clips/*`` figures (None without them):
    ``clips 98 | len min 1.2 mean 8.4 s | fail mean 0.05 max 0.40 (#17)``."""
    if "clips/length_min_s" not in metrics:
        return None
    worst = f" (#{metrics['clips/worst1_id']:.0f})" if "clips/worst1_id" in metrics else ""
    return (f"clips {metrics['clips/seen']:.0f} | len min {metrics['clips/length_min_s']:.2f} mean "
            f"{metrics['clips/length_mean_s']:.2f} s | fail mean {metrics['clips/failure_rate_mean']:.2f} max "
            f"{metrics['clips/failure_rate_max']:.2f}{worst}")


def drop_rows_after(path: Path, iteration: int) -> int:
    """Move the rows of a ``metrics.jsonl`` past ``iteration`` to ``metrics.dropped_after_<iteration>.jsonl``
    beside it (appended); returns how many moved. The file is rewritten atomically."""
    from locomimic.utils.files import write_text_atomic

    if not path.is_file():
        return 0
    keep, drop = [], []
    for line in path.read_text().splitlines(keepends=True):
        try:
            past = json.loads(line).get("iteration", 0) > iteration
        except (json.JSONDecodeError, AttributeError):  # a row cut by a kill mid-write: not a row
            past = True
        (drop if past else keep).append(line if line.endswith("\n") else line + "\n")
    if drop:
        with open(path.with_name(f"metrics.dropped_after_{iteration}.jsonl"), "a") as f:
            f.writelines(drop)
        write_text_atomic(path, "".join(keep))
    return len(drop)
