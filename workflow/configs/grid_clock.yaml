# Issue 20's comparison of method classes at equal budgets, the gait-clock
# class: the config's PPO from scratch with the phase of two periods (20 and 50
# env steps, as the clock20-50 probe of benchmarks/expert_recipes.py) appended
# to the observation, on cube and cross, two seeds, to 200k steps, evaluated
# every 10k steps on 5 episodes, at the default's physics (the reference
# physics). Each job's log has one "eval at N steps" line per point;
# benchmarks/teachers/grid.csv collects them:
#   .venv/bin/snakemake -j1 results-grid_clock/experts/cube/seed0/evaluations.csv --configfile workflow/configs/grid_clock.yaml
results_dir: results-grid_clock
logs_dir: logs/grid_clock
objects: [cube, cross]
expert_seeds: [0, 1]

expert_method: ppo

physics:
  gait_clock: [20, 50]

ppo:
  total_timesteps: 200000
  eval_every: 10000
  eval_episodes: 5
