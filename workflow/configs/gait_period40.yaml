# The default config with a gait of period 40 steps (0.4 s) instead of 20: on
# seed 0, the workflow's search plus a 40k-step residual gave the cube 127 and
# the cross 79 degrees (period 20: 95 and 64; benchmarks/teachers/README.md).
#   .venv/bin/snakemake -j2 results-gait40/tables/experts.md --configfile workflow/configs/gait_period40.yaml
results_dir: results-gait40
logs_dir: logs/gait40
gait:
  period: 40
physics:
  gait_clock: [40]
