# Default scale: a 2-core laptop, `snakemake -j2 results/tables/cpd_M100.csv` in
# under 3 hours. Every key is documented (with its default) in
# workflow/schemas/config.schema.yaml.
#
# Physics opts into the fast preset (substep 0.001 s, 20 solver iterations): 3.1x
# faster than the reference 0.0004 s, with the open-loop constant-grip scores of
# every object within 7% of it (benchmarks/env_speed.py). Resets restore a settled
# snapshot instead of settling each time (reset_mode: snapshot): history-free, half
# an episode of physics cheaper per reset, not the authors' episode bit for bit. The speed buys PPO
# steps: 200k per expert; the training reward is scaled by 0.01 so the value loss
# does not swamp the clipped policy gradient. 500 demonstration episodes per
# expert (the paper: 1000), so M = 100 is 20% of one demonstration.

objects: [cube, rect, bunny, cross, teddy]
expert_seeds: [0, 1]

physics:
  bullet_time_step: 0.001
  solver_iterations: 20
  reset_mode: snapshot
  init_noise: 0.02
  reward: paper

ppo:
  total_timesteps: 200000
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
  eval_every: 20000
  eval_episodes: 3

demos:
  episodes: 500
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
losses: [mse, nll, kl]
runs: 3

eval:
  episodes: 5
  seed: 0
