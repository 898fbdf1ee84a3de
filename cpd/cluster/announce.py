"""What a run merges: its config files, scale and ``results_dir``, said first.

``--configfile`` on the command line replaces the profile's ``configfile``
instead of adding to it, so "paper scale plus a site overlay" silently runs
the default scale. Every run first prints the config files it merged, the
scale and its ``results_dir``, and warns when they are not the profile's.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

PROFILE_FLAGS = ("--profile", "--workflow-profile")


def _profile_file(name: str) -> Path | None:
    """The config file of a profile given by path or by name, found as Snakemake finds it."""
    from snakemake.cli import get_profile_dir

    found = get_profile_dir(name)
    return None if found is None else found[1]


def profiles_in(argv: Sequence[str], environ: Mapping[str, str] = os.environ) -> list[Path]:
    """The profile files of this command line, in order (``--profile``, ``$SNAKEMAKE_PROFILE``).

    The workflow is not told which profiles Snakemake read, so this rereads its
    command line and looks each profile up as Snakemake does: a path, or a name
    in the working directory and the user's and site's config directories.
    """
    names: list[str] = []
    for i, arg in enumerate(argv):
        if arg in PROFILE_FLAGS and i + 1 < len(argv):
            names.append(argv[i + 1])
        elif arg.startswith(tuple(f"{flag}=" for flag in PROFILE_FLAGS)):
            names.append(arg.split("=", 1)[1])
    if not names and environ.get("SNAKEMAKE_PROFILE"):
        names.append(environ["SNAKEMAKE_PROFILE"])
    return [path for path in map(_profile_file, names) if path is not None]


def _read_yaml(path: str | Path) -> dict[str, Any]:
    import yaml

    try:
        data = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError):
        return {}
    return data if isinstance(data, dict) else {}


def profile_value(key: str, argv: Sequence[str] | None = None) -> Any:
    """The value of ``key`` in the last profile of this command line that sets it, or None."""
    found = None
    for path in profiles_in(sys.argv if argv is None else argv):
        found = _read_yaml(path).get(key, found)
    return found


def profile_setting(key: str, argv: Sequence[str] | None = None) -> str | None:
    """The profile file whose ``key`` this run uses (the last profile that sets it)."""
    found = None
    for path in profiles_in(sys.argv if argv is None else argv):
        if key in _read_yaml(path):
            found = os.fspath(path)
    return found


def profile_configfiles(argv: Sequence[str] | None = None) -> tuple[str, list[str]] | None:
    """The profile that sets ``configfile`` and its files, or None when no profile does."""
    found = None
    for path in profiles_in(sys.argv if argv is None else argv):
        value = _read_yaml(path).get("configfile")
        if value:
            found = (os.fspath(path), [value] if isinstance(value, str) else list(value))
    return found


def scale_of(configfiles: Sequence[str | Path]) -> str:
    """The scale a run's config files name: the last overlay from ``workflow/configs``."""
    known = [Path(path).stem for path in configfiles[1:] if Path(path).parent.name == "configs"]
    return known[-1] if known else "default"


def _missing(expected: Sequence[str | Path], merged: Sequence[str | Path]) -> list[str]:
    """The files of ``expected`` that ``merged`` lacks (compared as resolved paths)."""
    have = {Path(path).resolve() for path in merged}
    return [os.fspath(path) for path in expected if Path(path).resolve() not in have]


def describe_run(
    configfiles: Sequence[str | Path],
    config: Mapping[str, Any],
    profile: tuple[str, list[str]] | None,
    own_scales: Sequence[str] = (),
) -> list[str]:
    """The lines :func:`announce_run` prints: files merged, scale, results_dir, a mismatch.

    ``own_scales``: the run's overlays that set ``results_dir``, each a scale of
    its own (``workflow/configs/smoke.yaml``). Merging the profile's files under
    one of them would mix two scales' settings in one tree (the smoke experts
    become the paper's PPO), so the warning then says what it does instead of
    suggesting that merge.
    """
    overlays = [os.fspath(path) for path in configfiles[1:]]
    ppo, physics = config.get("ppo", {}), config.get("physics", {})
    lines = [
        f"cpd: config {' + '.join(os.fspath(p) for p in configfiles)}; "
        f"scale: {scale_of(configfiles)} ({len(config.get('objects', []))} objects x "
        f"{len(config.get('expert_seeds', []))} expert seeds, "
        f"{config.get('expert_method', 'ppo')} with {ppo.get('total_timesteps')} PPO steps each"
        " at substep "
        f"{physics.get('bullet_time_step')} s, {config.get('runs')} runs); "
        f"results_dir: {config.get('results_dir')}"
    ]
    if profile is None or not _missing(profile[1], overlays):
        return lines
    source, expected = profile
    warning = (
        f"cpd: warning: the profile {source} names configfile {' '.join(expected)}, "
        f"but this run merges {' + '.join(overlays) or 'no file'} over config.yaml: "
        "a --configfile on the command line replaces the profile's configfile, it "
        "does not add to it."
    )
    if own_scales:
        lines.append(
            f"{warning} This run is the {scale_of(configfiles)} scale on its own "
            f"({', '.join(own_scales)} sets results_dir), with the profile's cluster "
            "settings; that is what the command asks for. Do not add the profile's "
            "configfile to it: the two scales' settings would mix in one results_dir."
        )
    else:
        merged = [*expected, *(p for p in overlays if p not in expected)]
        lines.append(f"{warning} To keep it, name it first: --configfile {' '.join(merged)}")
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
    own = [path for path in files[1:] if "results_dir" in _read_yaml(path)]
    lines = describe_run(files, config, profile_configfiles(), own)
    logger.info(lines[0])
    for line in lines[1:]:
        logger.warning(line)
