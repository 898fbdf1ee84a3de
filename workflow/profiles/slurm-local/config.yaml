# The single-node cluster of workflow/profiles/slurm/local-cluster.sh, layered on
# the cluster profile (a later --profile overrides the top-level keys it sets):
#   workflow/profiles/slurm/local-cluster.sh start
#   snakemake --profile workflow/profiles/slurm --profile workflow/profiles/slurm-local \
#       results-smoke/tables/cpd_M100.csv --configfile workflow/configs/smoke.yaml
# Its partition "local" is the default one, so no slurm_partition is needed.
# It has no accounting database (sacct answers "accounting storage is disabled"):
# job states come from squeue, which keeps finished jobs for MinJobAge = 600 s,
# and jobs are submitted without an account (plugin 2.8.0 ignores
# slurm-no-account: it warns that it cannot guess one, then submits without -A).
slurm-status-command: squeue
slurm-no-account: true
# Smoke jobs take seconds: first status check after 2 s, not the default 40 s
# (the executor adds 10 s per check that finds no finished job, up to 180 s).
slurm-init-seconds-before-status-checks: 2
