"""The passive walker's curriculum, stage after stage, built on the ``PassiveWalker`` task:

FSM expert demos (:mod:`.demos`) -> behaviour cloning, four losses (:mod:`.bc`) -> BC-seeded PPO with
an annealed imitation loss, and PPO from scratch to compare (:mod:`.finetune`); deterministic and
ride-along evaluations (:mod:`.evaluation`), figures (:mod:`.plots`), the whole run
(:mod:`.pipeline`, ``locomimic-pipeline passive_walker``) and a Hydra sweep (:mod:`.sweep`). The off-policy
side (:mod:`.offpolicy`, ``locomimic-pipeline passive_walker_offpolicy``): the expert's transitions, then
SAC, MeanSAC and TD-MPC2 seeded with them and from scratch.

:func:`run` and :func:`summarize` (and :func:`run_offpolicy`, :func:`summarize_offpolicy`) are what the
task registers as its pipelines; they import the stages on first use, so registering the task costs no
matplotlib or PPO import.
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


def run_offpolicy(cfg, out: Path, compare: bool) -> dict:
    """The off-policy pipeline into ``out`` (:func:`.offpolicy.run_offpolicy`; it always trains both arms, so
    ``--compare`` changes nothing)."""
    from locomimic.tasks.passive_walker.curriculum.offpolicy import run_offpolicy as run_all

    return run_all(cfg, out)


def summarize_offpolicy(summary: dict) -> str:
    """The lines ``locomimic-pipeline passive_walker_offpolicy`` prints (:func:`.offpolicy.format_summary`)."""
    from locomimic.tasks.passive_walker.curriculum.offpolicy import format_summary

    return format_summary(summary)
