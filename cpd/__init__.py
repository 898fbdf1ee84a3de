"""Continual Policy Distillation for a simulated soft robotic hand.

One folder per stage of the pipeline, in the order the workflow runs them:

- ``sim``: the hand, the objects, the Gymnasium env, and rolling a policy out in it;
- ``experts``: PPO experts per object and seed, their checkpoints, the selection, their scores;
- ``demos``: the selected experts' rollouts sampled into versioned HDF5 files;
- ``distill``: the continual run (one student, a stream of experiences, a memory strategy);
- ``results``: tables, metrics, findings, the paper as data, figures, report pages;
- ``recordings``: rollouts written as rerun ``.rrd`` files.

Underneath, ``store`` versions the data (provenance, code hashes, the output cache,
lineage, checked reads); ``config``, ``seeds``, ``cluster`` and ``cli`` serve every stage.
"""

__version__ = "0.1.0"
