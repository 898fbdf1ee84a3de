# The previous default's experts: PPO from scratch, 100k steps, no gait clock in
# the observation (docs/results.md was measured with them). An overlay of
# config.yaml; its results go to their own tree:
#   .venv/bin/snakemake -j2 results-ppo_experts/tables/cpd_M100.csv --configfile workflow/configs/ppo_experts.yaml

results_dir: results-ppo_experts
logs_dir: logs/ppo_experts

expert_method: ppo

physics:
  gait_clock: []

ppo:
  total_timesteps: 100000
  eval_every: 20000
