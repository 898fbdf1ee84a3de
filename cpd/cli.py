"""The ``cpd`` command: verify a results tree, trace a result's lineage, compare two trees,
roll out a policy, manage the output cache.

Each subcommand is a thin layer over a library function (``cpd.store.lineage``,
``cpd.sim.evaluate``, ``cpd.recordings.record``). Exit status, the same for every command:
0 clean; 1 a check that found a problem (``verify``, ``diff``, ``check-config``, ``cache
verify``), which the output names; 2 an error (a missing or unreadable input, bad
arguments, as argparse's own), named on stderr.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from cpd.store.lineage import lineage, provenance_of, render, verify

FOUND, ERROR = 1, 2
"""Exit statuses: a check found a problem; the command could not do what it was asked."""


def _verify(args: argparse.Namespace) -> int:
    result = verify(args.results)
    print(result.report())
    return 0 if result.ok else FOUND


def _lineage(args: argparse.Namespace) -> int:
    path = Path(args.artifact)
    if not path.exists():
        print(f"cpd lineage: no such file: {path}", file=sys.stderr)
        return ERROR
    tree = lineage(path, args.root)
    if tree.stage is None:
        print(
            f"cpd lineage: {path} has no provenance record: not an artifact of the workflow "
            "(tables, runs, demonstrations, experts and their models have one)",
            file=sys.stderr,
        )
        return ERROR
    print(render(tree))
    return 0


def model_physics(model: Path) -> dict[str, Any]:
    """The physics settings a model was trained or distilled with, from its provenance.

    An expert's zips share their seed's ``meta.json``, a selected expert points
    at its seed through ``selected.json``, and a student's run ``meta.json``
    records the physics of its evaluation.
    """
    record = provenance_of(model)
    if record is not None and record.provenance.get("stage") == "select_expert":
        seed = json.loads(record.source.read_text())["seed"]
        record = provenance_of(model.parent / f"seed{seed}" / "best_model.zip")
    physics = None if record is None else record.provenance.get("config", {}).get("physics")
    if physics is None:
        raise ValueError(
            f"{model}: no recorded physics (expected the meta.json of an expert or a "
            "continual run beside it); pass --bullet-time-step etc. explicitly"
        )
    return dict(physics)


def _rollout(args: argparse.Namespace) -> int:
    from cpd.config import PhysicsConfig
    from cpd.experts.select import load_expert
    from cpd.recordings.record import record_rollout
    from cpd.sim.evaluate import episode_seeds, evaluate_policy

    model = Path(args.model)
    if not model.is_file():
        print(f"cpd rollout: no such model: {model}", file=sys.stderr)
        return ERROR
    physics = model_physics(model)
    physics.setdefault("reset_mode", "settle")  # recorded since reset modes exist
    physics.setdefault("gait_clock", [])  # recorded since gait clocks exist
    for key in ("bullet_time_step", "solver_iterations", "init_noise"):
        if getattr(args, key) is not None:
            physics[key] = getattr(args, key)
    config = PhysicsConfig.from_dict(physics)
    print(f"physics: {json.dumps(physics, sort_keys=True)}")
    stats = evaluate_policy(load_expert(model), args.object, config, args.episodes, args.seed)
    for i, score in enumerate(stats.scores):
        print(f"episode {i}: score {score:.2f} deg, return {stats.returns[i]:.1f}")
    print(f"mean score {stats.mean_score:.2f} deg over {args.episodes} episodes")
    if args.record is not None:  # episode 0 again: same reset seed, same actions
        first = episode_seeds(args.seed, 1)[0]
        summary = record_rollout(model, args.object, args.record, seed=first, **config.env_kwargs())
        print(f"recorded episode 0 to {args.record} (score {summary.score_deg:.2f} deg)")
    return 0


def _check_config(args: argparse.Namespace) -> int:
    from cpd.config import ConfigError, check_config, scale_name

    paths = ["config.yaml", *args.configfiles]
    try:
        config = check_config(paths)
    except ConfigError as error:
        print(f"cpd check-config: {error}", file=sys.stderr)
        return FOUND
    print(
        f"{' + '.join(paths)}: valid; scale {scale_name(config['results_dir'])}, "
        f"results_dir {config['results_dir']}"
    )
    return 0


def _plan(args: argparse.Namespace) -> int:
    from cpd.cluster.announce import profile_value
    from cpd.cluster.check import dry_run_verdict
    from cpd.config import check_config, scale_name
    from cpd.plan import PlannedJob, plan

    arguments = list(args.snakemake_args)
    configfiles = []  # every value after --configfile up to the next option, as Snakemake reads
    for k, arg in enumerate(arguments):
        if arg in ("--configfile", "--configfiles"):
            for value in arguments[k + 1 :]:
                if value.startswith("-"):
                    break
                configfiles.append(value)
    if not configfiles:  # as Snakemake does: the profile's, unless the command names some
        named = profile_value("configfile", ["snakemake", *arguments]) or []
        configfiles = [named] if isinstance(named, str) else list(named)
    config = check_config(["config.yaml", *configfiles])
    scale = scale_name(config["results_dir"])
    retries = int(profile_value("retries", ["snakemake", *arguments]) or 0)

    def limits(jobs: Sequence[PlannedJob]) -> str | None:
        return dry_run_verdict(jobs, config, scale, retries)

    print(plan(arguments, Path.cwd(), scale, limits))
    return 0


def _set_aside(args: argparse.Namespace) -> int:
    from cpd.store.inputs import set_aside_files

    files = set_aside_files(args.results)
    for path in files:
        print(f"{path} ({path.stat().st_size / 1e6:.1f} MB){' removed' if args.remove else ''}")
        if args.remove:
            path.unlink()
    print(f"{args.results}: {len(files)} set-aside files{' removed' if args.remove else ''}")
    return 0


def _diff(args: argparse.Namespace) -> int:
    from cpd.results.diff import diff_results

    try:
        result = diff_results(args.a, args.b)
    except (OSError, ValueError) as error:
        print(f"cpd diff: {error}", file=sys.stderr)
        return ERROR
    print(result.report(args.a, args.b))
    return 0 if result.empty else FOUND


def _cache_prune(args: argparse.Namespace) -> int:
    from cpd.store.cache import CACHE_ENV, OutputCache

    cache = OutputCache.from_environment()
    if cache is None:
        print(f"cpd cache: the cache is off (${CACHE_ENV}=off)")
        return 0
    removed, freed = cache.prune(args.older_than)
    print(f"{cache.directory}: removed {removed} entries, {freed / 1e6:.1f} MB")
    return 0


def _cache_verify(args: argparse.Namespace) -> int:
    from cpd.store.cache import CACHE_ENV, OutputCache

    cache = OutputCache.from_environment()
    if cache is None:
        print(f"cpd cache: the cache is off (${CACHE_ENV}=off)")
        return 0
    checked, bad = cache.verify(remove=args.remove)
    for entry, problem in bad:
        print(f"bad entry {entry}: {problem}{' (removed)' if args.remove else ''}")
    print(f"{cache.directory}: {checked} entries checked, {len(bad)} bad")
    return FOUND if bad and not args.remove else 0


def _verify_parser(commands: Any) -> None:
    check = commands.add_parser(
        "verify",
        help="check a results tree against its manifest",
        description="Re-hash every file listed in RESULTS/manifest.json, list missing, changed "
        "and unexpected files, and check every artifact's recorded upstream sha256 against "
        "the file it names. Reads only; exits 1 on any mismatch.",
    )
    check.add_argument("results", nargs="?", default="results", help="results directory")
    check.set_defaults(run=_verify)


def _lineage_parser(commands: Any) -> None:
    trace = commands.add_parser(
        "lineage",
        help="the artifacts that made a result",
        description="Print the tree of artifacts behind ARTIFACT (table -> runs -> "
        "demonstrations -> expert) with stage, config hash, code hash, seed and sha256.",
    )
    trace.add_argument(
        "artifact", help="a result file, e.g. results/tables/cpd_M100.csv (relative to --root)"
    )
    trace.add_argument("--root", default=".", help="workflow directory the paths start from")
    trace.set_defaults(run=_lineage)


def _rollout_parser(commands: Any) -> None:
    roll = commands.add_parser(
        "rollout",
        help="roll out an expert or student",
        description="Evaluate MODEL.zip (deterministic actions) on OBJECT with the physics "
        "its provenance records; with --record, also write episode 0 as a rerun .rrd.",
    )
    roll.add_argument("model", help="a saved policy (.zip): an expert or a student")
    roll.add_argument("--object", required=True, help="object to rotate, e.g. cube")
    roll.add_argument(
        "--episodes", type=int, default=1, help="deterministic episodes to roll out (default 1)"
    )
    roll.add_argument(
        "--seed", type=int, default=0, help="seed of the episodes' reset seeds (as in evaluation)"
    )
    roll.add_argument("--record", type=Path, help="write a recording of episode 0 here")
    roll.add_argument("--bullet-time-step", type=float, help="override the recorded substep")
    roll.add_argument("--solver-iterations", type=int, help="override the recorded iterations")
    roll.add_argument("--init-noise", type=float, help="override the recorded start noise")
    roll.set_defaults(run=_rollout)


def _check_config_parser(commands: Any) -> None:
    config_check = commands.add_parser(
        "check-config",
        help="check config files as the workflow would read them",
        description="Parse config.yaml and each overlay strictly (an error names file, line "
        "and column), merge them as snakemake --configfile does, and validate the result "
        "against the schema. Snakemake reads --configfile overlays before any workflow code "
        "runs, so for a broken overlay it only says 'Config file is not valid JSON or YAML': "
        "this names the file and line.",
    )
    config_check.add_argument(
        "configfiles", nargs="*", help="overlays, as given to --configfile (after config.yaml)"
    )
    config_check.set_defaults(run=_check_config)


def _plan_parser(commands: Any) -> None:
    estimate = commands.add_parser(
        "plan",
        help="what a snakemake command will cost, before it starts",
        description="Dry-run snakemake with these arguments (from the workflow directory) "
        "and estimate each rule's jobs and core-minutes, the total core-hours and the "
        "least wall time: from this machine's benchmark files of earlier runs where they "
        "exist, else from the figures measured for the shipped scales. "
        "Example: cpd plan -j2 results/tables/cpd_M100.csv",
    )
    estimate.add_argument(
        "snakemake_args", nargs=argparse.REMAINDER, help="arguments as given to snakemake"
    )
    estimate.set_defaults(run=_plan)


def _set_aside_parser(commands: Any) -> None:
    aside = commands.add_parser(
        "set-aside",
        help="list (or remove) the corrupt and stale files the workflow moved aside",
        description="A corrupt input is moved to NAME.corrupt and an output made from inputs "
        "that are gone to NAME.stale, so the next run rebuilds them; they stay for "
        "inspection. This lists them with their sizes; --remove deletes them.",
    )
    aside.add_argument("results", nargs="?", default="results", help="results directory")
    aside.add_argument("--remove", action="store_true", help="delete them")
    aside.set_defaults(run=_set_aside)


def _diff_parser(commands: Any) -> None:
    compare = commands.add_parser(
        "diff",
        help="what differs between two results trees",
        description="Compare two results directories: settings and stage code hashes as "
        "their artifacts' provenance records them, package versions, and every cell of "
        "their tables/*.csv (both values and b - a), with a paired 95%% interval where both "
        "trees hold the same continual runs and evaluation episodes. Exit 0 when nothing "
        "differs, 1 when something does, 2 on error.",
    )
    compare.add_argument("a", help="a results directory, e.g. results")
    compare.add_argument("b", help="another results directory")
    compare.set_defaults(run=_diff)


def _cache_parser(commands: Any) -> None:
    cache = commands.add_parser(
        "cache",
        help="manage the output cache",
        description="The content-addressed cache of job outputs ($CPD_CACHE, default "
        "~/.cache/cpd; CPD_CACHE=off disables it).",
    )
    cache_commands = cache.add_subparsers(dest="cache_command", required=True)
    prune = cache_commands.add_parser(
        "prune",
        help="delete entries not used for a while",
        description="Delete cache entries not restored or stored for --older-than days "
        "(0: everything), and partial entries that killed writers left.",
    )
    prune.add_argument(
        "--older-than",
        type=float,
        required=True,
        metavar="DAYS",
        help="remove entries not restored or stored for this many days (0: all)",
    )
    prune.set_defaults(run=_cache_prune)
    check_cache = cache_commands.add_parser(
        "verify",
        help="re-hash every entry",
        description="Re-hash every cache entry's files against the sha256 it recorded; "
        "exit 1 if any differs (unless --remove deleted them).",
    )
    check_cache.add_argument("--remove", action="store_true", help="delete the bad entries")
    check_cache.set_defaults(run=_cache_verify)


COMMANDS = (
    _verify_parser,
    _lineage_parser,
    _rollout_parser,
    _check_config_parser,
    _plan_parser,
    _set_aside_parser,
    _diff_parser,
    _cache_parser,
)
"""Each subcommand's parser, in ``cpd --help``'s order."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="cpd",
        description="Verify a results tree, trace a result's lineage, compare two trees, "
        "roll out a policy, manage the output cache.",
    )
    commands = parser.add_subparsers(dest="command", required=True)
    for add in COMMANDS:
        add(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args, unknown = parser.parse_known_args(argv)
    if args.command == "plan":  # snakemake's own options (-j2, --configfile) pass through
        args.snakemake_args = [*unknown, *args.snakemake_args]
    elif unknown:
        parser.error(f"unrecognized arguments: {' '.join(unknown)}")
    try:
        return args.run(args)
    except (FileNotFoundError, ValueError, PermissionError) as error:
        print(f"cpd {args.command}: {error}", file=sys.stderr)
        return ERROR


if __name__ == "__main__":
    sys.exit(main())
