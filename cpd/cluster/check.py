"""The Snakefile's ``onstart`` check: every job fits what its partition allows, or nothing runs."""

from __future__ import annotations

import atexit
import os
import subprocess
import sys
from collections.abc import Mapping, Sequence
from typing import Any

from cpd.cluster.announce import profile_setting, profile_value, scale_of
from cpd.cluster.limits import Partitions, UnknownPartition, read_partitions
from cpd.cluster.refusal import (
    CHECK_ENV,
    PROFILE,
    Request,
    over_limit,
    refusal,
    requests_of,
    submitted,
    update_minutes,
)
from cpd.plan import PlannedJob


def partition_verdict(
    requests: list[Request],
    partitions: Partitions,
    retries: int,
    update_min: float | None,
    profile: str = PROFILE,
) -> tuple[bool, str]:
    """(fits, message): the refusal, an unknown partition's error, or the line that all fit."""
    try:
        over = over_limit(requests, partitions)
    except UnknownPartition as error:
        return False, f"cpd: refusing to submit: {error}"
    if over:
        return False, refusal(
            over, retries, profile, partitions.default, partitions, update_min=update_min
        )
    longest = max((r.runtime_min or 0 for r in requests), default=0)
    return True, (
        f"cpd: every job fits its partition's limits ({partitions.describe()}; longest "
        f"request {longest:g} min)"
    )


def dry_run_verdict(
    jobs: Sequence[PlannedJob],
    config: Mapping[str, Any],
    scale: str,
    retries: int,
    run: Any = subprocess.run,
) -> str | None:
    """The same verdict for a dry run's jobs (``cpd plan``): Snakemake calls ``onstart``
    only when it runs jobs, so ``-n`` alone never reaches :func:`check_partition_limits`.

    Only jobs with a ``runtime`` count (a cluster profile sets one for every rule);
    local rules run in the main Snakemake. A dry run prints no group jobs, so a
    group's members are counted one by one. None when no job has a runtime.
    """
    counts: dict[tuple[str, str | None, float], int] = {}
    for job in jobs:
        runtime = job.resource("runtime")
        if job.local or runtime is None:
            continue
        key = (job.rule, job.resource("slurm_partition"), float(runtime))
        counts[key] = counts.get(key, 0) + 1
    if not counts:
        return None
    partitions = read_partitions(run)
    if partitions is None:
        return "cluster limits: not checked (no sinfo answers here)"
    requests = [
        Request(rule, (rule,), partition, runtime, count)
        for (rule, partition, runtime), count in counts.items()
    ]
    return partition_verdict(requests, partitions, retries, update_minutes(config, scale))[1]


def _checked(workflow: Any, executor: str | None) -> bool:
    """Whether to check: the main Snakemake, jobs for Slurm (or the check forced, or off)."""
    mode = os.environ.get(CHECK_ENV, "")
    if mode == "never" or not workflow.is_main_process:
        return False
    return executor == "slurm" or mode == "always"


def _verdict(workflow: Any, run: Any, keep: Any = submitted) -> tuple[bool, str] | None:
    """The check's verdict on the DAG Snakemake built; None where sinfo does not answer."""
    from snakemake.logging import logger

    partitions = read_partitions(run)
    if partitions is None:
        return None
    dag = workflow.dag
    # Finished ones too: after a dry run Snakemake's dry-run executor has 'finished' them.
    requests = requests_of(dag.needrun_jobs(exclude_finished=False), dag.get_job_group, keep)
    missing = sorted({rule for r in requests if r.runtime_min is None for rule in r.rules})
    if missing:
        logger.warning(
            f"cpd: no runtime for {', '.join(missing)}: submitted without --time, Slurm gives "
            f"them the partition's DefaultTime; set it in {PROFILE} (set-resources)"
        )
    scale = scale_of(["config.yaml", *workflow.overwrite_configfiles])
    return partition_verdict(
        requests,
        partitions,
        workflow.execution_settings.retries,
        update_minutes(workflow.config, scale),
        profile_setting("set-resources") or PROFILE,
    )


def requested_executor(argv: Sequence[str]) -> str | None:
    """The executor a command line asks for (``--executor``/``-e``, else its profile's).

    A dry run runs Snakemake's own dry-run executor, so the one the command
    names is read from the command line and the profiles.
    """
    for k, arg in enumerate(argv):
        if arg in ("--executor", "-e") and k + 1 < len(argv):
            return argv[k + 1]
        if arg.startswith("--executor="):
            return arg.split("=", 1)[1]
    named = profile_value("executor", argv)
    return str(named) if named else None


def after_dry_run(workflow: Any, run: Any = subprocess.run) -> None:
    """In a dry run, the same verdict once Snakemake has built and printed its DAG.

    Snakemake calls ``onstart`` only when it runs jobs, so the Snakefile registers
    this (at exit) for a dry run instead; it prints, and the dry run's exit code
    stays Snakemake's.
    """
    if not _checked(workflow, requested_executor(sys.argv)):
        return

    def report() -> None:
        if workflow.dag is None:  # the DAG was never built (an error before it)
            return
        # Under the dry-run executor every job counts as local; only all's kind is left out
        # (this workflow declares no localrules).
        verdict = _verdict(workflow, run, keep=lambda job: not job.is_norun)
        if verdict is not None:
            print(verdict[1], file=sys.stderr)

    atexit.register(report)


def check_partition_limits(workflow: Any, run: Any = subprocess.run) -> None:
    """Refuse, before any submission, jobs that ask for more time than their partition allows.

    Called from the Snakefile's ``onstart`` (after the DAG is built, before
    the first job is submitted), in the main Snakemake only and only with the
    ``slurm`` executor (``CPD_CHECK_PARTITIONS=always``: any executor). Silent
    when ``sinfo`` does not answer: not a Slurm host, nothing to compare with.
    """
    from snakemake.logging import logger
    from snakemake_interface_common.exceptions import WorkflowError

    plugin = getattr(workflow, "executor_plugin", None)
    if not _checked(workflow, getattr(plugin, "cli_prefix", None)):
        return
    verdict = _verdict(workflow, run)
    if verdict is None:
        return
    fits, message = verdict
    if not fits:
        logger.error(message)
        raise WorkflowError("jobs exceed their partition's limits (see above); nothing submitted")
    logger.info(message)
