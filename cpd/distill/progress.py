"""A continual run's progress: a log line per epoch and per experience, with rates and
ETAs, and the rows of its ``train_log.csv``; apart from the run's logic in
``cpd.distill.run``."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

from cpd.distill.trainer import EpochLog

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class EpochRecord:
    """One row of ``train_log.csv``."""

    experience: int
    trained_on: str
    epoch: int
    loss: float
    samples: int
    samples_per_s: float | None  # None: trained by the shared first experience's job,
    seconds: float | None  # which timed it in its own log


@dataclass
class Progress:
    """Progress lines: per epoch with the experience's training ETA, per experience with
    the run's ETA (experiences counted as equal shares, evaluation included)."""

    label: str
    n_experiences: int
    epochs: int
    start: float = field(default_factory=time.monotonic)

    def epoch(self, experience: int, log: EpochLog) -> None:
        logger.info(
            "%s: experience %d/%d, epoch %d/%d, loss %.4g, %.0f samples/s, training ETA %.0f s",
            self.label,
            experience + 1,
            self.n_experiences,
            log.epoch,
            self.epochs,
            log.mean_loss,
            log.samples_per_s,
            (self.epochs - log.epoch) * log.seconds,
        )

    def experience(self, experience: int, scores: str) -> None:
        elapsed = time.monotonic() - self.start
        remaining = self.n_experiences - experience - 1
        logger.info(
            "%s: experience %d/%d done, scores [deg] %s; elapsed %.0f s, ETA %.0f s",
            self.label,
            experience + 1,
            self.n_experiences,
            scores,
            elapsed,
            elapsed / (experience + 1) * remaining,
        )


@dataclass(frozen=True)
class EpochRecorder:
    """The trainer's ``on_epoch``: a ``train_log`` row and a progress line per epoch."""

    experience: int
    trained_on: str
    progress: Progress
    records: list[EpochRecord]

    def __call__(self, log: EpochLog) -> None:
        self.records.append(
            EpochRecord(
                self.experience,
                self.trained_on,
                log.epoch,
                log.mean_loss,
                log.samples,
                log.samples_per_s,
                log.seconds,
            )
        )
        self.progress.epoch(self.experience, log)
