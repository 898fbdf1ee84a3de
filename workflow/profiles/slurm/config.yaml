# Paper scale on a SLURM cluster (snakemake-executor-plugin-slurm):
#   snakemake --profile workflow/profiles/slurm
# Add the partition and account of your cluster on the command line, e.g.
#   --default-resources slurm_partition=cpu slurm_account=myproject
# Expert jobs checkpoint after every PPO update, so a preempted or timed-out job
# that is requeued or rerun resumes where it stopped.
executor: slurm
configfile: workflow/configs/paper.yaml
jobs: 200
latency-wait: 60
retries: 2
rerun-incomplete: true
printshellcmds: true
slurm-requeue: true
cores: 1
# Every rule has its runtime (minutes) and memory (MB) below, so a
# --default-resources on the command line (partition, account), which replaces
# this whole mapping, loses nothing.
default-resources:
  runtime: 60
  mem_mb: 2000
  cpus_per_task: 1
  disk_mb: 2000
set-threads:
  train_expert: 1
  sample_demos: 1
  record_rollout: 1
# Runtimes: the paper scale's expected time per job (README "Running on Slurm")
# with a margin of 1.8x or more; a job that still runs out resumes (experts) or
# restarts (the rest) on one of the 2 retries. Default scale, measured on 2 busy
# cores: an expert of 200k PPO steps 19-22 min, 500 demonstration episodes
# 3-4.5 min, a continual run 1-3.5 min (dt 0.001 s, 20 solver iterations). The
# paper's dt 0.0002 s is 4.8-5.5x slower per environment step (2.2x against
# 0.0004 s, which is 2.2-2.5x slower than 0.001 s).
set-resources:
  train_expert:
    # 20x the steps at 4.8-5.5x the cost per step: 31-40 h (50 h if 0.0004 s
    # is 3.1x slower than the fast preset); 72 h requested. A partition with a
    # lower MaxTime: set runtime to it, the retries resume from the checkpoint.
    # Memory: 0.39 GB peak RSS at smoke scale, plus ~0.1 GB of rollout buffer
    # (5 x 20000 observations) and 4 more environments; 3 GB lets 32 experts
    # share a 128 GB node.
    runtime: 4320
    mem_mb: 3000
  sample_demos:
    # 1000 episodes (2x) at 4.8-5.5x: 30-50 min.
    runtime: 180
    mem_mb: 4000
  # 5 x 1000 demonstration episodes (500k transitions, ~0.5 GB of observations):
  # Cumulative and Joint hold all of them; evaluation after every experience.
  # 2x the default's data: under 15 min per run. No checkpoints, so a wide margin.
  distill_replay:
    runtime: 240
    mem_mb: 8000
  distill_baseline:
    runtime: 240
    mem_mb: 8000
  distill_joint:
    runtime: 240
    mem_mb: 8000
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
