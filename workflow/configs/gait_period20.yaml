# The previous default's experts: a gait of period 20 steps (0.2 s) instead of 40.
# Measured 2026-12-20 (docs/experts.md): upright lower than period 40 on all five
# objects (cube 95 against 97, cross 64 against 78), at more wall time.
#   .venv/bin/snakemake -j2 results-gait20/tables/experts.md --configfile workflow/configs/gait_period20.yaml
results_dir: results-gait20
logs_dir: logs/gait20
gait:
  period: 20
physics:
  gait_clock: [20]
