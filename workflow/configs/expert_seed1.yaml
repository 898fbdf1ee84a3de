# Issue 20's second seed of the default expert recipe (gait of period 40 plus a
# PPO residual) on the two objects furthest below the goal, cube and cross: the
# gait search and the residual both draw from seed 1. Scores land in
# results-seed1/experts/{cube,cross}/scores.csv beside the default's seed 0:
#   .venv/bin/snakemake -j2 results-seed1/experts/cube/scores.csv results-seed1/experts/cross/scores.csv --configfile workflow/configs/expert_seed1.yaml
results_dir: results-seed1
logs_dir: logs/seed1
objects: [cube, cross]
expert_seeds: [1]
