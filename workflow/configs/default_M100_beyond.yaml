# default_M100 plus the strategies beyond the paper (LwF, OnlineEWC: they keep
# parameters, no demonstration; ReplayHerding: iCaRL's exemplar choice) beside the paper's; their metrics table
# (tables/metrics_M100.csv) gives each strategy's Avg row, forgetting, backward
# transfer and what it stores. Use after default_M100.yaml:
#   .venv/bin/snakemake -j2 results-default-M100/tables/metrics_M100.csv \
#     --configfile workflow/configs/default_M100.yaml workflow/configs/default_M100_beyond.yaml
strategies: [Naive, ReplayBR, ReplayRP, ReplayRPR, ReplayEX, Cumulative, ReplayHerding, LwF, OnlineEWC]
