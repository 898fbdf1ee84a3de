# Smoke scale: tiny budgets so the whole DAG runs in minutes on 2 cores (CI
# runs it; measured on 2 loaded cores: the cpd_M100 table below 4 min 27 s,
# the whole smoke scale 14.5 min). Results are meaningless; only the plumbing
# is exercised.
#   .venv/bin/snakemake -j2 results-smoke/tables/cpd_M100.csv --configfile workflow/configs/smoke.yaml

results_dir: results-smoke
logs_dir: logs/smoke

objects: [cube, rect]
expert_seeds: [0, 1]

# The default's experts (config.yaml: expert_method gait_residual), at a search of
# 2 generations of 2 candidates on 1 start.
gait:
  popsize: 2
  generations: 2
  starts: 1
  check_every: 1
  check_episodes: 1

physics:
  bullet_time_step: 0.001
  solver_iterations: 20
  reset_mode: snapshot
  init_noise: 0.0
  reward: paper
  gait_clock: [40]

ppo:
  total_timesteps: 200
  n_envs: 1
  n_steps: 100
  batch_size: 100
  n_epochs: 2
  learning_rate: 0.001
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  log_std_init: 0.0
  reward_scale: 1.0
  eval_every: 100
  eval_episodes: 1

demos:
  episodes: 2
  seed: 0

record:
  seed: 0

distill:
  epochs: 1
  batch_size: 100
  optimizer: adadelta
  lr: 1.0
  loss: kl
  priority: return

strategies: [Naive, ReplayBR, ReplayRP, ReplayRPR, ReplayEX, Cumulative, LwF, OnlineEWC]
memory_sizes: [100]
losses: [mse, kl]
runs: 1

eval:
  episodes: 1
  seed: 0
