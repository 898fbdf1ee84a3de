"""What this command asks for: its scale, whether it is a dry run, a target in another tree."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

from cpd.config.validate import SCHEMA_PATH


def scale_name(results_dir: str) -> str:
    """The scale a config makes, named by its results tree: ``results`` is the default
    scale's, ``results-NAME`` scale NAME's (``results-smoke``: smoke), else the tree's name.

    Read from the config's content, not its file names, so the same settings under
    another file name (or with keys reordered) label, and rerun, nothing new.
    """
    name = Path(results_dir).name
    return "default" if name == "results" else name.removeprefix("results-")


def is_dry_run(arguments: Sequence[str]) -> bool:
    """Whether this Snakemake command line is a dry run (``-n``, ``--dry-run``, ``-np``, ...),
    read with Snakemake's own parser: the Snakefile is parsed before Snakemake says."""
    from snakemake.cli import get_argument_parser

    known, _ = get_argument_parser().parse_known_args(list(arguments))
    return bool(known.dryrun)


def misplaced_target(
    arguments: Iterable[str], results_dir: str, configfiles: Sequence[str]
) -> str | None:
    """Why a requested ``results*/...`` path cannot be built with these config files, or None.

    Each scale writes its own tree, so ``results-smoke/...`` needs the smoke config;
    without this the user only hears that no rule produces the file.
    """
    shipped = SCHEMA_PATH.parents[1] / "configs"
    for target in arguments:
        root = target.split("/", 1)[0]
        if not root.startswith("results") or "/" not in target or root == results_dir:
            continue
        scale = root.removeprefix("results-")
        if root == "results":
            fix = "results/ is the default scale's (config.yaml alone): drop the --configfile"
        elif (shipped / f"{scale}.yaml").is_file():
            config = f"workflow/configs/{scale}.yaml"
            fix = f"its config is {config}: put --configfile {config} after the targets"
        else:
            fix = f"ask for {results_dir}/..., or add the config whose results_dir is {root}"
        return (
            f"{target} is outside this config's results_dir {results_dir!r} "
            f"({' + '.join(configfiles)}); {fix}."
        )
    return None
