# Default scale: a 2-core laptop, `snakemake -j2 results/tables/cpd_M100.csv` in
# about 3 hours. Every key is documented (with its default) in
# workflow/schemas/config.schema.yaml.
#
# The PPO budget is provisional: at the ~85 PPO steps/s measured per core on the
# first simulator (cube; teddy is slower), 2 seeds x 5 objects x 80k steps take
# about 1.3 h of the 3 h on 2 cores. Re-measure when the simulator changes.

objects: [cube, rect, bunny, cross, teddy]
expert_seeds: [0, 1]

physics:
  bullet_time_step: 0.0004
  init_noise: 0.0
  reward: paper

ppo:
  total_timesteps: 80000
  n_envs: 1
  n_steps: 2000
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
  reward_scale: 0.01
  eval_every: 10000
  eval_episodes: 1

demos:
  episodes: 100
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
memory_sizes: [100]
losses: [mse, nll, kl]
runs: 1

eval:
  episodes: 1
  seed: 0
