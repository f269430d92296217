"""The passive walker's curriculum, stage after stage, built on the ``PassiveWalker`` task:

FSM expert demos (:mod:`.demos`) -> behaviour cloning, four losses (:mod:`.bc`) -> BC-seeded PPO with
an annealed imitation loss, and PPO from scratch to compare (:mod:`.finetune`); deterministic and
ride-along evaluations (:mod:`.evaluation`), figures (:mod:`.plots`), the whole run
(:mod:`.pipeline`, ``locomimic-pipeline passive_walker``) and a Hydra sweep (:mod:`.sweep`).

:func:`run` and :func:`summarize` are what the task registers as its pipeline; they import the
stages on first use, so registering the task costs no matplotlib or PPO import.
"""

from __future__ import annotations

from pathlib import Path


def run(cfg, out: Path, compare: bool) -> dict:
    """Every stage into the run folder ``out`` (:func:`.pipeline.run_pipeline`); returns the summary."""
    from locomimic.tasks.passive_walker.curriculum.pipeline import run_pipeline

    return run_pipeline(cfg, out, compare)


def summarize(summary: dict) -> str:
    """The lines ``locomimic-pipeline`` prints (:func:`.pipeline.format_summary`)."""
    from locomimic.tasks.passive_walker.curriculum.pipeline import format_summary

    return format_summary(summary)
