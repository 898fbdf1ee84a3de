"""Continual Policy Distillation for a simulated soft robotic hand.

The package layout follows the pipeline: ``sim`` (the hand), ``experts`` (PPO),
``demos`` (HDF5 demonstrations), ``distill`` (continual distillation),
``evaluate`` (score matrices), ``tables`` (metrics and tables), ``record``
(rerun recordings).
"""

__version__ = "0.1.0"
