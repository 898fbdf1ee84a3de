# Paper scale: the paper's experiment on a cluster (see workflow/profiles/slurm).
#   .venv/bin/snakemake --profile workflow/profiles/slurm
# PPO as the authors ran it: 5 environments x 20000 steps per rollout, 4e6 steps
# in all per expert, 20 seeds per object; the authors' substep of 0.0002 s.

results_dir: results-paper
logs_dir: logs/paper

objects: [cube, rect, bunny, cross, teddy]
expert_seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19]
# The paper's method: PPO from scratch, no gait clock in the observation (the
# default's gait_residual is not measured at this scale).
expert_method: ppo

physics:
  bullet_time_step: 0.0002
  init_noise: 0.0
  reward: paper
  gait_clock: []

ppo:
  total_timesteps: 4000000
  n_envs: 5
  n_steps: 20000
  batch_size: 100
  n_epochs: 10
  learning_rate: 0.001
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  log_std_init: 0.0
  reward_scale: 1.0
  eval_every: 100000
  eval_episodes: 1

demos:
  episodes: 1000
  seed: 0

record:
  seed: 0

distill:
  epochs: 10
  batch_size: 100
  optimizer: adadelta
  lr: 1.0
  loss: kl
  priority: return

strategies: [Naive, ReplayBR, ReplayRP, ReplayRPR, ReplayEX, Cumulative]
memory_sizes: [10, 100, 1000]
losses: [mse, nll, kl, kl_exact]
runs: 10

eval:
  episodes: 1
  seed: 0
