# The default scale at one memory size (M = 100) and one loss (kl): the paper's
# findings that the runs of results/tables/cpd_M100.csv can check, plus Joint,
# at 109 jobs instead of the full default's 310; findings that need
# M = 10, M = 1000 or other losses say "not measured". Its own results tree:
# provenance records inputs relative to the file that records them, so the cache
# restores every job a default run stored.
#   .venv/bin/snakemake -j2 results-default-M100/findings.md --configfile workflow/configs/default_M100.yaml
results_dir: results-default-M100
logs_dir: logs/default-M100
memory_sizes: [100]
losses: [kl]
