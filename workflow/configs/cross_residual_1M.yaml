# Issue 35's one sub-decade prediction, tested directly: the default recipe (a
# period-40 gait found by CMA-ES, then a PPO residual) on the cross, seed 0,
# with the residual trained to 1M steps instead of 40k and evaluated every 50k
# steps on 5 episodes, at the default's physics (the reference physics). The
# grid's line put the cross's 128 degrees at 1-2 x 10^6 residual steps. One
# expert job; its log has one "eval at N steps" line per point, and its
# checkpoints resume exactly, so a stopped run continues where it was:
#   .venv/bin/snakemake -j1 results-cross_residual_1M/experts/cross/scores.csv --configfile workflow/configs/cross_residual_1M.yaml
results_dir: results-cross_residual_1M
logs_dir: logs/cross_residual_1M
objects: [cross]

ppo:
  total_timesteps: 1000000
  eval_every: 50000
  eval_episodes: 5
