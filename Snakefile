# Continual Policy Distillation of PPO controllers for a simulated soft hand.
# The table of contents: configuration, one file of rules per stage, the target.
# See README.md for how to run each scale and workflow/schemas for every setting.

from snakemake.utils import min_version, validate

min_version("9.0")


configfile: "config.yaml"


validate(config, "workflow/schemas/config.schema.yaml")


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/experts.smk"
include: "workflow/rules/demos.smk"
include: "workflow/rules/distill.smk"
include: "workflow/rules/tables.smk"
include: "workflow/rules/recordings.smk"
include: "workflow/rules/manifest.smk"


rule all:
    default_target: True
    input:
        part1_results(),
        cpd_results(),
        student_recordings(),
        MANIFEST,
