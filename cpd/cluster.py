"""Running the workflow on a Slurm cluster without silent waits or swapped configs.

Two checks of the main Snakemake, each against a failure that costs days at
the paper scale (the jobs' own guards, time slices and the expert lock, are in
:mod:`cpd.attempts`):

* :func:`check_partition_limits` (the Snakefile's ``onstart``): Slurm's default
  ``EnforcePartLimits=NO`` accepts a job that asks for more time than its
  partition's ``MaxTime`` and leaves it pending forever (``PartitionTimeLimit``)
  while Snakemake waits without a word. The check compares every job's
  requested ``runtime`` with ``sinfo``'s ``MaxTime`` before anything is
  submitted, and refuses with the rules and the setting that fixes it.
* :func:`announce_run`: ``--configfile`` on the command line replaces the
  profile's ``configfile`` instead of adding to it, so "paper scale plus a site
  overlay" silently runs the default scale. Every run first prints the config
  files it merged, the scale and its ``results_dir``, and says when they are
  not the profile's.

No job imports this module (the Snakefile does), so editing it reruns nothing.
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cpd.attempts import slurm_minutes

PROFILE = "workflow/profiles/slurm/config.yaml"
"""The cluster profile: the one file that sets runtimes and retries."""


def _hours(minutes: float) -> str:
    return f"{minutes / 60:.4g} h"


# --- Partition time limits ----------------------------------------------------

CHECK_ENV = "CPD_CHECK_PARTITIONS"
"""``always``: check with any executor (tests); ``never``: skip the check."""


@dataclass(frozen=True)
class Partitions:
    """Each Slurm partition's MaxTime in minutes (None: unlimited), and the default one."""

    max_minutes: dict[str, float | None]
    default: str | None

    def limit(self, partition: str | None) -> float | None:
        """MaxTime of ``partition`` (the default one if None); None if unlimited or unknown."""
        return self.max_minutes.get(partition or self.default or "")


def parse_sinfo(text: str) -> Partitions:
    """Partitions from ``sinfo -h -o "%P %l"`` (the default partition's name ends in ``*``)."""
    limits: dict[str, float | None] = {}
    default = None
    for line in text.splitlines():
        fields = line.split()
        if len(fields) != 2:
            continue
        name, limit = fields
        if name.endswith("*"):
            name = name.rstrip("*")
            default = name
        try:
            limits[name] = slurm_minutes(limit)
        except ValueError:
            continue
    return Partitions(limits, default)


def read_partitions(run: Any = subprocess.run) -> Partitions | None:
    """The partitions from ``sinfo``; None when there is no ``sinfo`` or it does not answer."""
    if shutil.which("sinfo") is None:
        return None
    try:
        answer = run(
            ["sinfo", "-h", "-o", "%P %l"], capture_output=True, text=True, timeout=30, check=False
        )
    except (OSError, subprocess.SubprocessError):
        return None
    if answer.returncode != 0:
        return None
    partitions = parse_sinfo(answer.stdout)
    return partitions if partitions.max_minutes else None


@dataclass(frozen=True)
class Request:
    """What the jobs of one rule (or one group of rules) ask Slurm for."""

    name: str  # rule name, or "group NAME (rule, rule)"
    rules: tuple[str, ...]
    partition: str | None  # slurm_partition; None: the cluster's default
    runtime_min: float | None  # None: no runtime, submitted without --time
    jobs: int


def requests_of(jobs: Iterable[Any], group_of: Any = lambda job: None) -> list[Request]:
    """One :class:`Request` per rule or group, partition and runtime among ``jobs``.

    ``jobs`` are Snakemake jobs (``rule.name``, ``resources``); ``group_of``
    maps a job to its group job (``dag.get_job_group``), which is submitted as
    one Slurm job with the sum of its members' runtimes.
    """
    counts: dict[tuple[str, tuple[str, ...], str | None, float | None], int] = {}
    seen_groups: set[int] = set()
    for job in jobs:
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
    """The requests whose runtime exceeds their partition's MaxTime, with that MaxTime."""
    over = []
    for request in requests:
        limit = partitions.limit(request.partition)
        if limit is not None and request.runtime_min is not None and request.runtime_min > limit:
            over.append((request, limit))
    return over


def slices_retries(runtime_min: float, retries: int, max_min: float) -> int:
    """Retries that give an expert in slices of ``max_min`` the training time it has now.

    Now: ``retries + 1`` attempts of ``runtime_min``. In slices, one attempt
    more than that time needs, for the part of each slice lost at its end
    (at most 1.25 PPO updates and 5 minutes, see :class:`cpd.attempts.SliceTimer`).
    """
    return math.ceil((retries + 1) * runtime_min / max_min)


def refusal(
    over: Sequence[tuple[Request, float]],
    retries: int,
    profile: str = PROFILE,
    default_partition: str | None = None,
    partitions: Partitions | None = None,
) -> str:
    """The message that stops a run whose jobs would wait forever, and what fixes it."""
    lines = [
        f"cpd: refusing to submit: {len(over)} rule(s) or group(s) ask for more time than "
        "their Slurm partition's MaxTime, and Slurm (EnforcePartLimits=NO, its default) "
        "would keep their jobs pending forever (PartitionTimeLimit) while Snakemake waits:"
    ]
    fixes: dict[str, float] = {}
    new_retries = retries
    for request, limit in over:
        partition = request.partition or f"{default_partition or '?'} (the default)"
        lines.append(
            f"  {request.name}: {request.jobs} job(s) of {request.runtime_min:g} min "
            f"({_hours(request.runtime_min or 0)}); partition {partition} allows "
            f"{limit:g} min ({_hours(limit)})"
        )
        if not request.name.startswith("group "):  # a group's members share its limit
            fixes[request.name] = min(fixes.get(request.name, limit), limit)
        if "train_expert" in request.rules and request.runtime_min is not None:
            new_retries = max(new_retries, slices_retries(request.runtime_min, retries, limit))
    settings = "\n".join(
        f"    {rule}:\n      runtime: {limit:g}" for rule, limit in sorted(fixes.items())
    )
    if fixes:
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
    roomy = [
        name
        for name, limit in (partitions.max_minutes.items() if partitions else ())
        if limit is None or limit >= longest
    ]
    lines.append(
        "Or choose a partition with a longer MaxTime"
        + (f" ({', '.join(roomy)} allows all of these)" if roomy else ' (sinfo -o "%P %l")')
        + f": --default-resources slurm_partition={roomy[0] if roomy else 'NAME'}. "
        f"To skip this check: {CHECK_ENV}=never."
    )
    return "\n".join(lines)


def check_partition_limits(workflow: Any, run: Any = subprocess.run) -> None:
    """Refuse, before any submission, jobs that ask for more time than their partition allows.

    Called from the Snakefile's ``onstart`` (after the DAG is built, before
    the first job is submitted), in the main Snakemake only and only with the
    ``slurm`` executor (``CPD_CHECK_PARTITIONS=always``: any executor). Silent
    when ``sinfo`` does not answer: not a Slurm host, nothing to compare with.
    """
    from snakemake.logging import logger
    from snakemake_interface_common.exceptions import WorkflowError

    mode = os.environ.get(CHECK_ENV, "")
    plugin = getattr(workflow, "executor_plugin", None)
    executor = getattr(plugin, "cli_prefix", None)
    if mode == "never" or not workflow.is_main_process:
        return
    if executor != "slurm" and mode != "always":
        return
    partitions = read_partitions(run)
    if partitions is None:
        return
    dag = workflow.dag
    requests = requests_of(dag.needrun_jobs(), dag.get_job_group)
    missing = sorted({rule for r in requests if r.runtime_min is None for rule in r.rules})
    if missing:
        logger.warning(
            f"cpd: no runtime for {', '.join(missing)}: submitted without --time, Slurm gives "
            f"them the partition's DefaultTime; set it in {PROFILE} (set-resources)"
        )
    over = over_limit(requests, partitions)
    if over:
        message = refusal(
            over,
            workflow.execution_settings.retries,
            profile_setting("set-resources") or PROFILE,
            partitions.default,
            partitions,
        )
        logger.error(message)
        raise WorkflowError("jobs exceed their partition's MaxTime (see above); nothing submitted")
    limits = ", ".join(
        f"{name}{'*' if name == partitions.default else ''} "
        f"{'unlimited' if limit is None else f'{limit:g} min'}"
        for name, limit in partitions.max_minutes.items()
    )
    longest = max((r.runtime_min or 0 for r in requests), default=0)
    logger.info(
        f"cpd: every job fits its partition's MaxTime (sinfo: {limits}; longest request "
        f"{longest:g} min)"
    )


# --- What a run merges ----------------------------------------------------------


def profiles_in(argv: Sequence[str], environ: Mapping[str, str] = os.environ) -> list[Path]:
    """The profile files of this command line, in order (``--profile``, ``$SNAKEMAKE_PROFILE``).

    The workflow is not told which profiles Snakemake read, so this rereads
    its command line; a profile given by name (not by path) is not found, and
    then nothing is compared.
    """
    names: list[str] = []
    for i, arg in enumerate(argv):
        if arg in ("--profile", "--workflow-profile") and i + 1 < len(argv):
            names.append(argv[i + 1])
        elif arg.startswith(("--profile=", "--workflow-profile=")):
            names.append(arg.split("=", 1)[1])
    if not names and environ.get("SNAKEMAKE_PROFILE"):
        names.append(environ["SNAKEMAKE_PROFILE"])
    files = []
    for name in names:
        path = Path(name)
        for candidate in (path, path / "profile.yaml", path / "config.yaml"):
            if candidate.is_file():
                files.append(candidate)
                break
    return files


def _read_profile(path: Path) -> dict[str, Any]:
    import yaml

    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError):
        return {}
    return data if isinstance(data, dict) else {}


def profile_setting(key: str, argv: Sequence[str] | None = None) -> str | None:
    """The profile file whose ``key`` this run uses (the last profile that sets it)."""
    found = None
    for path in profiles_in(sys.argv if argv is None else argv):
        if key in _read_profile(path):
            found = os.fspath(path)
    return found


def profile_configfiles(argv: Sequence[str] | None = None) -> tuple[str, list[str]] | None:
    """The profile that sets ``configfile`` and its files, or None when no profile does."""
    found = None
    for path in profiles_in(sys.argv if argv is None else argv):
        value = _read_profile(path).get("configfile")
        if value:
            found = (os.fspath(path), [value] if isinstance(value, str) else list(value))
    return found


def _missing(expected: Sequence[str | Path], merged: Sequence[str | Path]) -> list[str]:
    """The files of ``expected`` that ``merged`` lacks (compared as resolved paths)."""
    have = {Path(path).resolve() for path in merged}
    return [os.fspath(path) for path in expected if Path(path).resolve() not in have]


def describe_run(
    configfiles: Sequence[str | Path],
    config: Mapping[str, Any],
    profile: tuple[str, list[str]] | None,
) -> list[str]:
    """The lines :func:`announce_run` prints: files merged, scale, results_dir, a mismatch."""
    overlays = [os.fspath(path) for path in configfiles[1:]]
    known = [Path(path).stem for path in overlays if Path(path).parent.name == "configs"]
    scale = known[-1] if known else "default"
    ppo, physics = config.get("ppo", {}), config.get("physics", {})
    lines = [
        f"cpd: config {' + '.join(os.fspath(p) for p in configfiles)}; "
        f"scale: {scale} ({len(config.get('objects', []))} objects x "
        f"{len(config.get('expert_seeds', []))} expert seeds, "
        f"{config.get('expert_method', 'ppo')} with {ppo.get('total_timesteps')} PPO steps each"
        " at substep "
        f"{physics.get('bullet_time_step')} s, {config.get('runs')} runs); "
        f"results_dir: {config.get('results_dir')}"
    ]
    if profile is not None and _missing(profile[1], overlays):
        source, expected = profile
        lines.append(
            f"cpd: warning: the profile {source} names configfile {' '.join(expected)}, "
            f"but this run merges {' + '.join(overlays) or 'no file'} over config.yaml: "
            "a --configfile on the command line replaces the profile's configfile, it "
            "does not add to it. To keep it, name it first: --configfile "
            f"{' '.join([*expected, *(p for p in overlays if p not in expected)])}"
        )
    return lines


def _shown(path: str | Path) -> str:
    """``path`` relative to the working directory when it is inside it."""
    relative = os.path.relpath(path)
    return os.fspath(path) if relative.startswith("..") else relative


def announce_run(workflow: Any, config: Mapping[str, Any]) -> None:
    """Print, first, what this run merged and where it writes (the Snakefile calls it).

    In the main Snakemake only: the jobs' own Snakemakes are given the same
    files explicitly.
    """
    if not workflow.is_main_process:
        return
    from snakemake.logging import logger

    files = ["config.yaml", *map(_shown, workflow.overwrite_configfiles)]
    lines = describe_run(files, config, profile_configfiles())
    logger.info(lines[0])
    for line in lines[1:]:
        logger.warning(line)
