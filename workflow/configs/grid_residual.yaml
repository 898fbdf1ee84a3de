# Issue 20's comparison of method classes at equal budgets, the gait class: the
# default recipe (a period-40 gait found by CMA-ES, then a PPO residual) on cube
# and cross, two seeds, with the residual trained to 200k steps instead of 40k
# and evaluated every 10k steps on 5 episodes, at the default's physics (the
# reference physics). Each job's log has one "eval at N steps" line per point;
# benchmarks/teachers/grid.csv collects them:
#   .venv/bin/snakemake -j1 results-grid_residual/experts/cube/seed1/evaluations.csv --configfile workflow/configs/grid_residual.yaml
results_dir: results-grid_residual
logs_dir: logs/grid_residual
objects: [cube, cross]
expert_seeds: [0, 1]

ppo:
  total_timesteps: 200000
  eval_every: 10000
  eval_episodes: 5
