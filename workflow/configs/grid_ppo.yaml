# Issue 20's comparison of method classes at equal budgets, the PPO class: the
# config's PPO from scratch (no gait, no gait clock) on cube and cross, two
# seeds, to 200k steps, evaluated every 10k steps on 5 episodes, at the
# default's physics (the reference physics). Each job's log has one "eval at N
# steps" line per point; benchmarks/teachers/grid.csv collects them:
#   .venv/bin/snakemake -j1 results-grid_ppo/experts/cross/seed0/evaluations.csv --configfile workflow/configs/grid_ppo.yaml
results_dir: results-grid_ppo
logs_dir: logs/grid_ppo
objects: [cube, cross]
expert_seeds: [0, 1]

expert_method: ppo

physics:
  gait_clock: []

ppo:
  total_timesteps: 200000
  eval_every: 10000
  eval_episodes: 5
