# Issue 20's budget curve for the paper scale: the config's PPO from scratch on
# the cube to 1M environment steps at the reference physics (substep 0.0004 s,
# the default's training physics), evaluated every 50k steps on 5 episodes. One
# expert job; its log has one "eval at N steps" line per point, and its
# checkpoints resume exactly, so a stopped run continues where it was:
#   .venv/bin/snakemake -j1 results-ppo_cube_1M/experts/cube/scores.csv --configfile workflow/configs/ppo_cube_1M.yaml
results_dir: results-ppo_cube_1M
logs_dir: logs/ppo_cube_1M
objects: [cube]

expert_method: ppo

physics:
  gait_clock: []

ppo:
  total_timesteps: 1000000
  eval_every: 50000
  eval_episodes: 5
