# Default scale: a 2-core laptop. `.venv/bin/cpd plan -j2 results/tables/cpd_M100.csv`
# prints what `.venv/bin/snakemake -j2 results/tables/cpd_M100.csv` will cost here
# (5.2 core-hours at 10 runs, at least 2.6 h with two cores; docs/results.md). Every key is documented (with its default) in
# workflow/schemas/config.schema.yaml; `.venv/bin/cpd check-config` checks a config.
#
# Physics is the reference physics (substep 0.0004 s, the paper's is 0.0002 s, and PyBullet's
# 50 solver iterations): experts trained at the fast preset (0.001 s, 20
# iterations) lost up to 84% of their score at the reference physics (the teddy:
# 248 -> 39 degrees), so they were exploiting the preset (docs/experts.md).
# Resets restore a settled snapshot instead of settling each time (reset_mode:
# snapshot): history-free and 0.3-0.5 s of physics cheaper per episode; experts
# are scored at the authors' settling reset as well (scores.csv, tables/experts.csv).
# The reference physics costs 2.2x the preset per PPO step, so each expert
# gets one seed and a gait search plus 40k residual steps (below), so that
# cpd_M100 stays within a few hours; the training reward is scaled by 0.01 so
# the value loss does not swamp the clipped policy gradient. 500 demonstration episodes per expert (the paper: 1000);
# M counts episodes of the paper's 1000-episode demonstration, so M = 100 keeps 50
# episodes here, the paper's 10% (docs/design.md, "What M counts").

objects: [cube, rect, bunny, cross, teddy]
expert_seeds: [0]

# Experts: a periodic gait of 40 steps (0.4 s) found by CMA-ES (10 generations of 10
# candidates, each scored on 4 perturbed starts by its upright score: a tumble earns
# nothing), then PPO trains a residual on top of it (40k
# steps, the ppo section's settings) that may move each torque by 0.5 x its
# network output. PPO from scratch plateaus at one stroke (the cube 85 degrees at
# 100k steps); a gait regrasps (docs/experts.md, benchmarks/teachers). The
# observation carries the gait's phase (gait_clock), the students' too. Period 40
# scored higher upright than period 20 on all five objects, at less wall time
# (docs/experts.md; workflow/configs/gait_period20.yaml reruns period 20).
expert_method: gait_residual
gait:
  period: 40
  harmonics: 1
  popsize: 10
  generations: 10
  starts: 4
  sigma: 0.8
  objective: upright_score
  check_every: 5
  check_episodes: 10
  residual_scale: 0.5

physics:
  bullet_time_step: 0.0004
  reset_mode: snapshot
  init_noise: 0.02
  reward: paper
  gait_clock: [40]

ppo:
  total_timesteps: 40000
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
# The paper's 10 runs per cell (docs/results.md, "The paper's ten runs"): 3 left the
# replay strategies and Cumulative untold apart at M = 100.
runs: 10

# Each expert seed keeps its 3 best checkpoints by training evaluation; selection
# re-scores them on 10 episodes of its own and keeps the best in-hand score
# (docs/design.md, "Selection on fresh episodes").
selection:
  top_k: 3
  episodes: 10

eval:
  episodes: 5
  seed: 0
