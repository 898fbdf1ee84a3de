"""Running the workflow on a Slurm cluster without silent waits or swapped configs.

Two checks of the main Snakemake, each against a failure that costs days at
the paper scale (the jobs' own guards, time slices and the expert lock, are in
:mod:`cpd.attempts`):

* :func:`check_partition_limits` (the Snakefile's ``onstart``, module
  :mod:`cpd.cluster.check`): Slurm's default ``EnforcePartLimits=NO`` accepts a
  job that asks for more time than its partition allows and leaves it pending
  forever while Snakemake waits without a word. The check compares every job's
  requested ``runtime`` with the partition's MaxTime and the user's QOS and
  association MaxWall (:mod:`cpd.cluster.limits`) before anything is
  submitted, and refuses with fixes that can finish
  (:mod:`cpd.cluster.refusal`).
* :func:`announce_run` (:mod:`cpd.cluster.announce`): every run first prints
  the config files it merged, the scale and its ``results_dir``, and says when
  they are not the profile's.

No job imports this package (the Snakefile does), so editing it reruns nothing.
"""

from cpd.cluster.announce import announce_run
from cpd.cluster.check import after_dry_run, check_partition_limits

__all__ = ["after_dry_run", "announce_run", "check_partition_limits"]
