"""One attempt of an expert job: its time slice and its exclusive lock.

Imported by :mod:`cpd.experts`, so this file is part of the code hash of every
rule whose script reaches it: an edit here reruns the experts (and makes them
ignore their checkpoints). The workflow-side checks, which change more often,
are in the package :mod:`cpd.cluster`, which no job imports.

* :class:`SliceTimer`: an expert that needs more than its partition's MaxTime
  trains in slices. Near the end of its Slurm time limit (or of
  ``CPD_SLICE_SECONDS``) the job stops right after a checkpoint and exits
  non-zero; Snakemake's ``retries`` submit the next slice, which resumes from
  that checkpoint. A clean stop, not Slurm's kill: the time limit's SIGTERM
  would otherwise land mid-update and waste the update.
* :class:`ExpertLock`: after a crash of the main Snakemake and ``--unlock``, a
  still-running expert job would get a second Slurm job for the same expert,
  both writing one checkpoint directory. The second one waits for the first
  (naming it: pid, host, Slurm job id), then resumes from its checkpoint.

Only the standard library at import time (stable-baselines3 is imported by
:meth:`SliceTimer.callback`).
"""

from __future__ import annotations

import errno
import fcntl
import logging
import os
import re
import shutil
import socket
import subprocess
import time
from collections.abc import Mapping
from datetime import UTC, datetime
from pathlib import Path
from typing import IO, Any

log = logging.getLogger(__name__)

SLICE_ENV = "CPD_SLICE_SECONDS"
"""Wall seconds one job may train an expert for (overrides the Slurm time limit)."""

SLICE_RESERVE_S = 300.0
"""Seconds kept free at a slice's end for the last writes and Slurm's own slack."""

SLICE_UPDATES = 1.25
"""A slice stops when less than this many of its longest updates (and the reserve) are left."""


# --- Slurm time strings -----------------------------------------------------


_SLURM_TIME = re.compile(r"^(?:(?P<days>\d+)-)?(?P<rest>\d+(?::\d+){0,2})$")


def slurm_minutes(text: str) -> float | None:
    """Minutes of a Slurm time (``sinfo %l``, ``squeue %L``, ``--time``); None if unlimited.

    Slurm writes ``MM``, ``MM:SS``, ``HH:MM:SS``, ``D-HH``, ``D-HH:MM`` or
    ``D-HH:MM:SS`` (a day prefix changes the meaning of the fields after it).
    ``infinite``/``unlimited`` (and ``NOT_SET``, a job without a limit) are None.
    """
    text = text.strip()
    if text.lower() in {"infinite", "unlimited", "not_set", "none"}:
        return None
    match = _SLURM_TIME.match(text)
    if match is None:
        raise ValueError(f"not a Slurm time: {text!r}")
    fields = [int(part) for part in match["rest"].split(":")]
    if match["days"] is not None:
        days = int(match["days"])
        hours, minutes, seconds = [*fields, 0, 0][:3]
    else:
        days = 0
        hours, minutes, seconds = {1: (0, fields[0], 0), 2: (0, *fields)}.get(
            len(fields), tuple(fields)
        )
    return days * 1440 + hours * 60 + minutes + seconds / 60


def _clock(seconds: float) -> str:
    """``h:mm:ss`` for a log line."""
    seconds = round(seconds)
    return f"{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


# --- Slices ------------------------------------------------------------------


class SliceEnded(SystemExit):
    """Raised right after a checkpoint when the next PPO update would not fit the slice.

    A ``SystemExit``: the job ends with status 1 and this message, without a
    traceback, and Snakemake's ``retries`` start the next slice.
    """


def slurm_time_left_s(job_id: str | None = None, run: Any = subprocess.run) -> float | None:
    """Seconds until this Slurm job's time limit (``squeue %L``); None when unknown or unlimited."""
    job_id = job_id or os.environ.get("SLURM_JOB_ID")
    if not job_id or shutil.which("squeue") is None:
        return None
    try:
        answer = run(
            ["squeue", "-h", "-j", job_id, "-o", "%L"],
            capture_output=True,
            text=True,
            timeout=30,
            check=False,
        )
        minutes = slurm_minutes(answer.stdout.strip().splitlines()[0])
    except (OSError, subprocess.SubprocessError, ValueError, IndexError):
        return None
    return None if minutes is None else minutes * 60


def slice_budget_s(environ: Mapping[str, str] = os.environ) -> float | None:
    """This job's wall budget for training, in seconds from now; None: no limit.

    ``CPD_SLICE_SECONDS`` when set (any scheduler, and tests), else the time
    left of the Slurm job this runs in. Without either, training runs to the
    end (and a job killed at its limit still resumes, one update later).
    """
    if environ.get(SLICE_ENV):
        return float(environ[SLICE_ENV])
    return slurm_time_left_s(environ.get("SLURM_JOB_ID"))


class SliceTimer:
    """Ends training after a checkpoint when the next update would overrun the slice.

    Checked at the start of each rollout, after the expert's own callback has
    written the checkpoint of the update before it: the job stops when the
    time left is less than 1.25 times its longest update so far plus
    :data:`SLICE_RESERVE_S` (or a tenth of the budget, if smaller). The first
    update of a slice always runs, so every slice makes progress.
    """

    def __init__(self, budget_s: float, clock: Any = time.monotonic) -> None:
        self.budget_s = budget_s
        self.clock = clock
        self.start = clock()
        self.reserve_s = min(SLICE_RESERVE_S, budget_s / 10)
        self.longest_update_s = 0.0
        self._rollouts = 0
        self._update_start = self.start

    def should_stop(self) -> bool:
        """Call at the start of each rollout: True if the job should end now."""
        now = self.clock()
        self._rollouts += 1
        if self._rollouts > 1:  # an update (and its checkpoint) has just finished
            self.longest_update_s = max(self.longest_update_s, now - self._update_start)
        self._update_start = now
        left = self.budget_s - (now - self.start)
        return self._rollouts > 1 and left < SLICE_UPDATES * self.longest_update_s + self.reserve_s

    def message(self, step: int) -> str:
        return (
            f"slice ended at step {step} after {_clock(self.clock() - self.start)} of its "
            f"{_clock(self.budget_s)} (longest update {_clock(self.longest_update_s)}; the "
            "next would not fit): checkpoint written, the next attempt resumes from it"
        )

    def callback(self, inner: Any = None) -> Any:
        """A stable-baselines3 callback that raises :class:`SliceEnded`, after ``inner``."""
        from stable_baselines3.common.callbacks import BaseCallback, CallbackList

        timer = self

        class _Slice(BaseCallback):
            def _on_step(self) -> bool:
                return True

            def _on_rollout_start(self) -> None:
                if timer.should_stop():
                    message = timer.message(self.num_timesteps)
                    logging.getLogger(__name__).warning("%s", message)
                    raise SliceEnded(message)

        return _Slice() if inner is None else CallbackList([inner, _Slice()])


def slice_callback(inner: Any = None, environ: Mapping[str, str] = os.environ) -> Any:
    """``inner`` plus a :class:`SliceTimer` when this job has a wall budget, else ``inner``."""
    budget = slice_budget_s(environ)
    if budget is None:
        return inner
    return SliceTimer(budget).callback(inner)


# --- One job per expert --------------------------------------------------------


class ExpertBusy(SystemExit):
    """Another job holds this expert's checkpoint directory (``wait=False``)."""


class LockUnsupported(SystemExit):
    """The file system of the checkpoint directory has no ``flock``."""


LOCK_ENV = "CPD_EXPERT_LOCK"
"""``off``: train without the lock (a file system without ``flock``; one workflow per tree)."""

WAIT_LOG_S = 600.0
"""How often a job waiting for another's lock says so in its log."""

# errno values by which a file system says it has no flock (Lustre mounted
# noflock: ENOSYS; some NFS and FUSE mounts: EOPNOTSUPP, ENOLCK, EINVAL).
_NO_FLOCK = {errno.ENOSYS, errno.EOPNOTSUPP, errno.ENOLCK, errno.EINVAL}


def _holder() -> str:
    job = os.environ.get("SLURM_JOB_ID")
    since = datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    slurm = f"Slurm job {job}" if job else "not a Slurm job"
    return f"pid {os.getpid()} on {socket.gethostname()}, {slurm}, since {since}"


class ExpertLock:
    """An exclusive ``flock`` on ``{checkpoint_dir}.lock``, held while one job trains the expert.

    A file beside the directory, not in it: a fresh start removes the whole
    directory, and a lock file removed while held would let a second job lock
    a new one. The holder writes its pid, host and Slurm job id into the file.
    A second job (a leftover of a crashed run beside its rerun) waits for the
    holder, logging who it is every :data:`WAIT_LOG_S`, then resumes from the
    holder's last checkpoint: if the holder finished, that is the end of
    training and the second job rewrites the same bytes, so neither a retry
    is spent nor the winner's outputs lost. With ``wait=False`` it exits with
    :class:`ExpertBusy` instead. The kernel releases ``flock`` when the
    holder dies, so a crashed job never blocks its successor. ``flock`` works
    across the nodes of a cluster on NFS v4, Lustre and GPFS (``flock`` mount
    option); where the file system refuses it, :class:`LockUnsupported` says
    what to do, and ``CPD_EXPERT_LOCK=off`` trains without the guard.
    """

    def __init__(
        self,
        checkpoint_dir: Path,
        wait: bool = True,
        poll_s: float = 5.0,
        environ: Mapping[str, str] = os.environ,
    ) -> None:
        self.path = Path(f"{os.fspath(checkpoint_dir).rstrip('/')}.lock")
        self._handle: IO[str] | None = None
        if environ.get(LOCK_ENV, "").lower() == "off":
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        handle: IO[str] = open(self.path, "a+")  # noqa: SIM115 (held until release)
        waited_s = 0.0
        while True:
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                handle.seek(0)
                holder = handle.read().strip() or "a job that has not written its name yet"
                if not wait:
                    handle.close()
                    raise self._busy(checkpoint_dir, holder) from None
                if waited_s % WAIT_LOG_S < poll_s:
                    log.warning(
                        "%s is being trained by another job (%s); waiting for it (%.0f s so "
                        "far), then resuming from its last checkpoint",
                        checkpoint_dir,
                        holder,
                        waited_s,
                    )
                time.sleep(poll_s)
                waited_s += poll_s
            except OSError as error:
                handle.close()
                if error.errno not in _NO_FLOCK:
                    raise
                raise LockUnsupported(
                    f"cannot lock {self.path}: its file system does not support flock "
                    f"({os.strerror(error.errno)}). Mount it with flock support (Lustre: "
                    f"-o flock; NFS: v4 with locking), or set {LOCK_ENV}=off to train without "
                    "the lock, and then never run two workflows on the same results_dir."
                ) from None
        handle.seek(0)
        handle.truncate()
        handle.write(_holder() + "\n")
        handle.flush()
        self._handle = handle

    @staticmethod
    def _busy(checkpoint_dir: Path, holder: str) -> ExpertBusy:
        message = (
            f"{checkpoint_dir} is being trained by another job ({holder}); "
            "this job exits without touching it. If that job is a leftover of "
            "a crashed run, let it finish or cancel it (scancel), then rerun."
        )
        log.error("%s", message)  # in the job's log too
        return ExpertBusy(message)

    def __enter__(self) -> ExpertLock:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()

    def release(self) -> None:
        """Unlock (the file stays: removing it could race with a job locking it)."""
        if self._handle is not None:
            fcntl.flock(self._handle, fcntl.LOCK_UN)
            self._handle.close()
            self._handle = None
