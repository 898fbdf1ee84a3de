# Workstation scale (issue 35): the default config with per-object expert recipes
# where the teachers' data favour a longer budget; every other object keeps the
# default's recipe (a period-40 gait + a 40k-step PPO residual), which already
# reaches the paper's single-expert student on rect, bunny and teddy.
#   cube: PPO from scratch to 1M steps. Its 1M-step expert scored 140.7 degrees, 1.4x
#     the default's gait expert (benchmarks/teachers/ppo_cube_1M.csv); the observation
#     carries the gait clock every expert and the student share, so this is the
#     "PPO + gait clock" class, which led the cube at 200k steps (126 against 102).
#   cross: gait + residual to 1M residual steps, the one sub-decade prediction of the
#     grid (128 degrees at 1-2 x 10^6 residual steps; benchmarks/teachers/README.md).
# Each long expert evaluates every 50k steps on 5 episodes and resumes from its
# checkpoints. Measured cost per expert on a 2-core machine: benchmarks/teachers.
# `cpd plan -j2 results-workstation/tables/cpd_M100.csv --configfile ...` prices it
# at 95 jobs, 10.1 core-hours (the two long experts 5.2 of them; the rest at the
# default's figures, cpd/data/job_minutes.csv); the three default experts and the
# cross's gait restore from a default run's cache.
#   .venv/bin/snakemake -j2 results-workstation/tables/cpd_M100.csv --configfile workflow/configs/workstation.yaml
results_dir: results-workstation
logs_dir: logs/workstation

expert_overrides:
  cube:
    expert_method: ppo
    ppo: {total_timesteps: 1000000, eval_every: 50000, eval_episodes: 5}
  cross:
    ppo: {total_timesteps: 1000000, eval_every: 50000, eval_episodes: 5}
