# Paper scale on a SLURM cluster (snakemake-executor-plugin-slurm), see docs/cluster.md:
#   snakemake --profile workflow/profiles/slurm \
#       --configfile workflow/configs/paper.yaml site.yaml \
#       --default-resources slurm_partition=cpu slurm_account=myproject
# Name the config explicitly: a --configfile on the command line replaces the
# configfile below instead of adding to it (the run's first line says which
# files it merged, and warns when paper.yaml is missing). A --default-resources
# on the command line replaces the whole default-resources below, and a
# --set-resources the whole set-resources: change runtimes here (or in a copy).
# Before submitting anything, the workflow compares every job's runtime with
# its partition's MaxTime (sinfo) and refuses, naming the rules and the fix.
executor: slurm
configfile: workflow/configs/paper.yaml
jobs: 200
latency-wait: 60
# 5 attempts: an expert trains in slices of its runtime (24 h below), each
# resuming from the last checkpoint, and needs 2 of them at the CPU times
# measured below (4 at the slowest wall time measured); the rest are for
# failures. Every rule gets them: a rule that
# fails for good is tried 5 times (the short ones cost minutes).
retries: 4
rerun-incomplete: true
printshellcmds: true
slurm-requeue: true
cores: 1
# Every rule has its runtime (minutes) and memory (MB) under set-resources, so a
# --default-resources on the command line (partition, account), which replaces
# this whole mapping, loses nothing (tests/test_slurm_profile.py checks it).
default-resources:
  runtime: 60
  mem_mb: 2000
  cpus_per_task: 1
  disk_mb: 2000
set-threads:
  search_gait: 1
  train_expert: 1
  sample_demos: 1
  record_rollout: 1
# Runtimes: the paper scale's time per job, measured at its physics (substep
# 0.0002 s, 50 solver iterations, snapshot resets) on 2 shared cores (load 4-6,
# so wall times are 1.3-2.9x the CPU times; a dedicated cluster core should be
# near the CPU time):
#   PPO step, with its share of the update (one update of 5 x 400 steps, 10
#   epochs of batches of 100, as the paper's 5 x 20000): CPU 19.0 ms (cube),
#   24.0 (rect), 23.6-26.1 (cross), 26.6 (bunny), 29.1 (teddy); wall here
#   25.6-30.8 ms (cube) to 38.6-77.3 (bunny).
#   Evaluation episode (reset + 100 steps): CPU 1.4-1.6 s (unseen cylinder,
#   plank) to 1.6-2.8 s (cube to teddy); wall here 2.3-4.2 s.
set-resources:
  search_gait:
    # expert_method gait_residual only. The default's search (10 generations of 10
    # candidates on 4 starts, 400 episodes) took 13-18 CPU min at 0.0004 s
    # (benchmarks/teachers); the paper's substep doubles it: 4x that.
    runtime: 150
    mem_mb: 1000
  train_expert:
    # 4e6 steps: 21 h (cube) to 32 h (teddy) of CPU; 28-86 h wall under this
    # machine's load. Requested: slices of 24 h (many partitions allow it), each
    # stopping after a checkpoint when the next update (100k steps: 32-48 min
    # of CPU, up to 129 min wall here) would not fit, so a slice trains at
    # least 24 h - 66 min (- 166 min at that wall time); the 5 attempts give an
    # expert 115 h (106 h): 3.5x the slowest CPU time, 1.2x the slowest wall
    # time measured here. With a partition that allows 72 h, 4320 here trains
    # each expert in one job.
    # Memory: 0.39 GB peak RSS at smoke scale, plus ~0.1 GB of rollout buffer
    # (5 x 20000 observations) and 4 more environments; 3 GB lets 32 experts
    # share a 128 GB node.
    runtime: 1440
    mem_mb: 3000
  sample_demos:
    # 1000 episodes of 1.6-2.8 s CPU (2.3-4.2 s wall here): 26-46 min of CPU,
    # 38-70 min wall here; 2.6x the slowest.
    runtime: 180
    mem_mb: 4000
  # 5 x 1000 demonstration episodes (500k transitions, ~0.5 GB of observations):
  # Cumulative and Joint hold all of them; evaluation after every experience.
  # 2x the default's data: under 15 min per run. No checkpoints, so a wide margin.
  # The first experience shared by a run's strategies: one experience's training and
  # evaluation, about a fifth of a run (under 3 min at 2x the default's data), so 30
  # min fits a short partition with a wide margin.
  distill_first:
    runtime: 30
    mem_mb: 4000
  distill_replay:
    runtime: 240
    mem_mb: 8000
  distill_baseline:
    runtime: 240
    mem_mb: 8000
  distill_joint:
    runtime: 240
    mem_mb: 8000
  score_unseen:
    # 145 policies (5 experts, 140 final students) x 2 unseen objects x 1
    # episode: 290 episodes of 1.4-1.6 s CPU (2.8-3.3 s wall here), 7-8 min of
    # CPU, 14-16 min wall here; 3.8x the slowest.
    runtime: 60
    mem_mb: 2000
  # Short jobs (seconds to a few minutes each), run in groups (below).
  select_expert:
    runtime: 5
    mem_mb: 1000
  evaluate_expert:
    runtime: 15
    mem_mb: 2000
  record_rollout:
    runtime: 5
    mem_mb: 2000
  table_cpd:
    runtime: 5
    mem_mb: 1000
  table_loss:
    runtime: 5
    mem_mb: 1000
  table_baselines:
    runtime: 5
    mem_mb: 1000
  table_experts:
    runtime: 5
    mem_mb: 1000
  paper_comparison:
    runtime: 5
    mem_mb: 1000
  figure_scores_replay:
    runtime: 5
    mem_mb: 1000
  figure_scores_baseline:
    runtime: 5
    mem_mb: 1000
  figure_avg_vs_memory:
    runtime: 5
    mem_mb: 1000
  figure_learning_curves:
    runtime: 5
    mem_mb: 1000
  manifest:
    # sha256 of every result (~2 GB at paper scale).
    runtime: 30
    mem_mb: 1000
# Short jobs share SLURM jobs, so 112 of the paper's 397 jobs become 9:
# per object, its expert selection and evaluation (5 jobs); the 75 recordings
# in 3 jobs of 25; tables, figures and the manifest in one job. The members of
# a group job run one after another on one core (cores: 1; without it a group
# asks for one core per member that could run in parallel, 25 for a recordings
# job), and it asks for the sum of their runtimes (recordings: 125 min, the
# summary job about 160 min). cores limits group jobs only, not how many jobs
# run at once (jobs).
groups:
  select_expert: expert_post
  evaluate_expert: expert_post
  record_rollout: recordings
  table_cpd: summary
  table_loss: summary
  table_baselines: summary
  table_experts: summary
  paper_comparison: summary
  figure_scores_replay: summary
  figure_scores_baseline: summary
  figure_avg_vs_memory: summary
  figure_learning_curves: summary
  manifest: summary
group-components:
  recordings: 25
  summary: 100
