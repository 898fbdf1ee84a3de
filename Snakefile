# Continual Policy Distillation of PPO controllers for a simulated soft hand.
# The table of contents: configuration, one file of rules per stage, the target.
# See README.md for how to run each scale and workflow/schemas for every setting.

import sys

from snakemake.logging import logger
from snakemake.utils import min_version

from cpd.cluster import after_dry_run, announce_run, check_partition_limits
from cpd.config import ConfigError, check_config_files, is_dry_run, validate_config
from cpd.distill.plugins import use_strategy_modules
from cpd.recovery import advise_after_kill
from cpd.store.lineage import made_from_as_recorded

min_version("9.0")

# Strict YAML (duplicate keys, syntax errors with file and line) and a strict
# schema (integers are integers) before Snakemake plans or deletes anything;
# a bad config ends the run with its message alone, no traceback.
try:
    check_config_files(["config.yaml", *workflow.overwrite_configfiles])
except ConfigError as error:
    sys.exit(f"cpd: {error}")


configfile: "config.yaml"


try:
    config.update(validate_config(config))
except ConfigError as error:
    sys.exit(f"cpd: {error}")
# Strategies of the user's own files, for this process and every job it starts.
use_strategy_modules(config["strategy_modules"])
# First: the config files merged, the scale and results_dir (and a warning when
# they are not the profile's: a --configfile replaces the profile's configfile).
announce_run(workflow, config)
# After a killed run: the commands that recover, before Snakemake's own refusal.
advise_after_kill(workflow)


# Before the first submission (slurm executor): refuse jobs whose runtime exceeds
# their partition's MaxTime, which Slurm would keep pending forever.
onstart:
    check_partition_limits(workflow)


# A dry run never calls onstart: the same verdict once Snakemake has printed its plan.
DRY_RUN = is_dry_run(sys.argv[1:])
if DRY_RUN:
    after_dry_run(workflow)


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/common_cpd.smk"
include: "workflow/rules/experts.smk"
include: "workflow/rules/demos.smk"
include: "workflow/rules/distill.smk"
include: "workflow/rules/results.smk"
include: "workflow/rules/recordings.smk"
include: "workflow/rules/manifest.smk"


# Only the planning Snakemake: a cluster job's own Snakemake would see the
# outputs of jobs still running as gone. A dry run (and `cpd plan`) changes
# nothing: it says what a real run would set aside.
if workflow.is_main_process:
    if DRY_RUN:
        for stale in stale_outputs(made_from_as_recorded(made_from())):
            logger.warning(
                f"{stale}: made from inputs that are gone; a real run would move it to "
                f"{stale}.stale and rebuild it (this dry run changed nothing and does not "
                "plan that rebuild)"
            )
    else:
        for stale in set_aside_stale(made_from_as_recorded(made_from())):
            logger.warning(
                f"{stale}: made from inputs that are gone; moved to {stale}.stale to rebuild it"
            )


rule all:
    default_target: True
    input:
        part1_results(),
        cpd_results(),
        student_recordings(),
        MANIFEST,
