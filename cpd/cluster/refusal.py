"""The MaxTime refusal: which jobs would wait forever, and only fixes that can finish.

A job asking for more time than its partition allows stays pending forever
under Slurm's default ``EnforcePartLimits=NO``. Cutting its runtime is a fix
only for a rule that resumes (an expert, which checkpoints after every PPO
update and trains in slices, :class:`cpd.attempts.SliceTimer`), and only when
one slice holds an update and the slice's reserve: a slice always runs its
first update, so a shorter one is killed every time and spends every retry.
Every other rule needs a partition that holds its whole runtime.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from cpd.attempts import SLICE_RESERVE_S, SLICE_UPDATES
from cpd.cluster.limits import Partitions
from cpd.plan import SHIPPED, shipped_minutes

PROFILE = "workflow/profiles/slurm/config.yaml"
"""The cluster profile: the one file that sets runtimes and retries."""

CHECK_ENV = "CPD_CHECK_PARTITIONS"
"""``always``: check with any executor (tests); ``never``: skip the check."""

RESUMING_RULES = frozenset({"train_expert"})
"""Rules whose jobs resume from a checkpoint, so they can train in slices."""


def _hours(minutes: float) -> str:
    return f"{minutes / 60:.4g} h"


@dataclass(frozen=True)
class Request:
    """What the jobs of one rule (or one group of rules) ask Slurm for."""

    name: str  # rule name, or "group NAME (rule, rule)"
    rules: tuple[str, ...]
    partition: str | None  # slurm_partition; None: the cluster's default
    runtime_min: float | None  # None: no runtime, submitted without --time
    jobs: int


def submitted(job: Any) -> bool:
    """Whether Slurm gets this job: not ``all`` (nothing to run), not a local rule."""
    return not getattr(job, "is_norun", False) and not getattr(job, "is_local", False)


def requests_of(
    jobs: Iterable[Any], group_of: Any = lambda job: None, keep: Any = submitted
) -> list[Request]:
    """One :class:`Request` per rule or group, partition and runtime among ``jobs``.

    ``jobs`` are Snakemake jobs (``rule.name``, ``resources``); ``group_of``
    maps a job to its group job (``dag.get_job_group``), which is submitted as
    one Slurm job with the sum of its members' runtimes. Jobs that ``keep``
    refuses are left out (by default those never submitted: ``all``, which has
    nothing to run, and local rules, run by the main Snakemake).
    """
    counts: dict[tuple[str, tuple[str, ...], str | None, float | None], int] = {}
    seen_groups: set[int] = set()
    for job in jobs:
        if not keep(job):
            continue
        group = group_of(job)
        if group is not None:
            if id(group) in seen_groups:
                continue
            seen_groups.add(id(group))
            rules = tuple(sorted({member.rule.name for member in group.jobs}))
            name = f"group {group.groupid} ({', '.join(rules)})"
            resources = group.resources
            partition = next(
                (
                    member.resources.get("slurm_partition")
                    for member in group.jobs
                    if member.resources.get("slurm_partition")
                ),
                None,
            )
        else:
            rules = (job.rule.name,)
            name = job.rule.name
            resources = job.resources
            partition = resources.get("slurm_partition")
        runtime = resources.get("runtime")
        key = (name, rules, partition or None, None if runtime is None else float(runtime))
        counts[key] = counts.get(key, 0) + 1
    return [Request(*key, jobs=count) for key, count in sorted(counts.items(), key=str)]


def over_limit(requests: Iterable[Request], partitions: Partitions) -> list[tuple[Request, float]]:
    """The requests whose runtime exceeds what their partition allows, with that limit.

    Raises :class:`cpd.cluster.limits.UnknownPartition` for a partition the cluster lacks.
    """
    over = []
    for request in requests:
        limit = partitions.limit(request.partition)
        if limit is not None and request.runtime_min is not None and request.runtime_min > limit:
            over.append((request, limit))
    return over


def min_slice_minutes(update_minutes: float) -> float:
    """The shortest slice that ends with a checkpoint: its updates and the reserve."""
    return SLICE_UPDATES * update_minutes + SLICE_RESERVE_S / 60


def slices_retries(runtime_min: float, retries: int, max_min: float) -> int:
    """Retries that give an expert in slices of ``max_min`` the training time it has now.

    Now: ``retries + 1`` attempts of ``runtime_min``. In slices, one attempt
    more than that time needs, for the part of each slice lost at its end
    (at most 1.25 PPO updates and 5 minutes, see :class:`cpd.attempts.SliceTimer`).
    """
    return math.ceil((retries + 1) * runtime_min / max_min)


def update_minutes(config: Mapping[str, Any], scale: str, path: Any = SHIPPED) -> float | None:
    """Minutes of one PPO update at ``scale``: its measured expert job over its updates.

    From ``cpd/data/job_minutes.csv`` (the paper scale: 1620 min for 40 updates
    of 5 x 20000 steps, 40.5 min each); None when the scale has no measured
    expert job.
    """
    measured = shipped_minutes(scale, path).get("train_expert")
    ppo = config.get("ppo", {})
    try:
        per_update = int(ppo["n_steps"]) * int(ppo.get("n_envs", 1))
        updates = math.ceil(int(ppo["total_timesteps"]) / per_update)
    except (KeyError, TypeError, ValueError, ZeroDivisionError):
        return None
    if measured is None or updates < 1:
        return None
    return measured[0] / updates


def _needs(request: Request, limit: float, update_min: float | None) -> str | None:
    """Why cutting ``request``'s runtime to ``limit`` cannot finish; None when it can."""
    if not set(request.rules) <= RESUMING_RULES:
        return "it has no checkpoints, so a shorter runtime would only kill it"
    if update_min is None:
        return "no measured PPO update time for this scale (cpd/data/job_minutes.csv)"
    shortest = min_slice_minutes(update_min)
    if limit < shortest:
        return (
            f"a slice must hold one PPO update ({update_min:.3g} min measured) and its "
            f"reserve: at least {shortest:.4g} min, and a shorter one is killed every time"
        )
    return None


def refusal(
    over: Sequence[tuple[Request, float]],
    retries: int,
    profile: str = PROFILE,
    default_partition: str | None = None,
    partitions: Partitions | None = None,
    update_min: float | None = None,
) -> str:
    """The message that stops a run whose jobs would wait forever, and what fixes it.

    ``update_min``: minutes of one PPO update at this scale (:func:`update_minutes`).
    """
    lines = [
        f"cpd: refusing to submit: {len(over)} rule(s) or group(s) ask for more time than "
        "their Slurm partition allows, and Slurm (EnforcePartLimits=NO, its default) "
        "would keep their jobs pending forever (PartitionTimeLimit) while Snakemake waits:"
    ]
    fixes: dict[str, float] = {}
    new_retries = retries
    for request, limit in over:
        partition = request.partition or f"{default_partition or '?'} (the default)"
        runtime = request.runtime_min or 0
        lines.append(
            f"  {request.name}: {request.jobs} job(s) of {runtime:g} min "
            f"({_hours(runtime)}); partition {partition} allows {limit:g} min ({_hours(limit)})"
        )
        if request.name.startswith("group "):  # a group's members share its limit
            continue
        reason = _needs(request, limit, update_min)
        if reason is None:
            fixes[request.name] = min(fixes.get(request.name, limit), limit)
            new_retries = max(new_retries, slices_retries(runtime, retries, limit))
        else:
            shortest = runtime
            if set(request.rules) <= RESUMING_RULES and update_min is not None:
                shortest = min(runtime, min_slice_minutes(update_min))
            lines.append(
                f"    not fixed by a shorter runtime: {reason}; it needs a partition "
                f"with MaxTime >= {shortest:.4g} min"
            )
    if fixes:
        settings = "\n".join(
            f"    {rule}:\n      runtime: {limit:g}" for rule, limit in sorted(fixes.items())
        )
        lines.append(
            f"Fix: in {profile}, under set-resources (not --set-resources on the command "
            "line: it would replace the profile's whole set-resources), set\n" + settings
        )
    grouped = [request.name for request, _ in over if request.name.startswith("group ")]
    if grouped:
        lines.append(
            "Groups: a group job asks for the sum of its members' runtimes; for "
            f"{', '.join(grouped)}: lower its group-components in {profile}, or its "
            "members' runtimes."
        )
    if new_retries > retries:
        lines.append(
            f"  and retries: {new_retries} (now {retries}): experts then train in slices of "
            "the partition's MaxTime, each resuming from the last checkpoint, and the "
            "attempts keep the training time the profile gives an expert now."
        )
    longest = max(request.runtime_min or 0 for request, _ in over)
    roomy = []
    for name in partitions.max_minutes if partitions else ():
        allowed = partitions.limit(name) if partitions else None
        if allowed is None or allowed >= longest:
            roomy.append(name)
    lines.append(
        "Or choose a partition with a longer MaxTime"
        + (f" ({', '.join(roomy)} allows all of these)" if roomy else ' (sinfo -o "%P %l")')
        + f": --default-resources slurm_partition={roomy[0] if roomy else 'NAME'}. "
        f"To skip this check: {CHECK_ENV}=never."
    )
    return "\n".join(lines)
