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
default-resources:
  runtime: 60
  mem_mb: 2000
  cpus_per_task: 1
  disk_mb: 2000
set-threads:
  train_expert: 1
  sample_demos: 1
  record_rollout: 1
set-resources:
  train_expert:
    # 4e6 steps at ~50 steps/s (0.0002 s substeps) plus evaluation; reruns resume.
    runtime: 2880
    mem_mb: 4000
  sample_demos:
    # 1000 episodes of 100 steps.
    runtime: 240
    mem_mb: 4000
  record_rollout:
    runtime: 30
    mem_mb: 2000
  select_expert:
    runtime: 10
    mem_mb: 1000
  manifest:
    runtime: 30
    mem_mb: 1000
  evaluate_expert:
    runtime: 30
    mem_mb: 2000
  # 5 x 1000 demonstration episodes (500k transitions, ~0.5 GB of observations):
  # Cumulative and Joint hold all of them; evaluation after every experience.
  distill_replay:
    runtime: 720
    mem_mb: 8000
  distill_baseline:
    runtime: 720
    mem_mb: 8000
  distill_joint:
    runtime: 480
    mem_mb: 8000
