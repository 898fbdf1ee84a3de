"""Continual distillation of expert PPO policies into one student.

``student`` builds and saves the PPO student, ``losses`` holds the distillation losses,
``strategies`` the memory strategies (what to train on as experiences arrive) and
``trainer`` the supervised loop that ties them together.
"""

from cpd.distill.losses import LOSSES, ExpertTargets, get_loss
from cpd.distill.strategies import (
    STRATEGIES,
    MemoryGroup,
    Strategy,
    TrainingData,
    Transitions,
    concatenate_experiences,
    make_strategy,
)
from cpd.distill.student import make_student, policy_gaussian, save_student
from cpd.distill.trainer import EpochLog, distill

__all__ = [
    "LOSSES",
    "STRATEGIES",
    "EpochLog",
    "ExpertTargets",
    "MemoryGroup",
    "Strategy",
    "TrainingData",
    "Transitions",
    "concatenate_experiences",
    "distill",
    "get_loss",
    "make_strategy",
    "make_student",
    "policy_gaussian",
    "save_student",
]
