"""What a Slurm cluster allows one job: its partition's MaxTime and its QOS/association MaxWall.

``sinfo`` gives each partition's MaxTime; ``sacctmgr`` (where the accounting
database answers) the MaxWall of the user's associations and of their QOS.
Slurm enforces the tightest of them, so a job must fit all three.
"""

from __future__ import annotations

import getpass
import shutil
import subprocess
from dataclasses import dataclass, field
from typing import Any

from cpd.attempts import slurm_minutes

ANY_PARTITION = ""
"""The key of a MaxWall that holds in every partition (an association without one)."""


class UnknownPartition(ValueError):
    """A job names a partition the cluster does not have; sbatch would refuse it."""


def _tightest(*limits: float | None) -> float | None:
    known = [limit for limit in limits if limit is not None]
    return min(known) if known else None


@dataclass(frozen=True)
class Partitions:
    """Each partition's MaxTime in minutes (None: unlimited), the default one, and MaxWalls.

    ``wall_minutes`` maps a partition (or :data:`ANY_PARTITION`) to the tightest
    association or QOS MaxWall that applies there; ``wall_note`` says where it
    was read, or why it was not.
    """

    max_minutes: dict[str, float | None]
    default: str | None
    wall_minutes: dict[str, float | None] = field(default_factory=dict)
    wall_note: str = "QOS and association MaxWall not read"

    def limit(self, partition: str | None) -> float | None:
        """The minutes a job in ``partition`` (the default one if None) may run; None: no limit.

        Raises :class:`UnknownPartition` for a partition ``sinfo`` does not list.
        """
        name = partition or self.default
        if name is not None and name not in self.max_minutes:
            known = ", ".join(self.max_minutes) or "none"
            raise UnknownPartition(
                f"partition {name!r} is not one of this cluster's ({known}; "
                'sinfo -o "%P %l"): sbatch would refuse its jobs'
            )
        return _tightest(
            self.max_minutes.get(name) if name is not None else None,
            self.wall_minutes.get(name or ANY_PARTITION),
            self.wall_minutes.get(ANY_PARTITION),
        )

    def describe(self) -> str:
        """One line: every partition's MaxTime (the default starred) and the MaxWall note."""
        limits = ", ".join(
            f"{name}{'*' if name == self.default else ''} "
            f"{'unlimited' if limit is None else f'{limit:g} min'}"
            for name, limit in self.max_minutes.items()
        )
        return f"sinfo: {limits}; {self.wall_note}"


def parse_sinfo(text: str) -> Partitions:
    """Partitions from ``sinfo -h -o "%P %l"`` (the default partition's name ends in ``*``)."""
    limits: dict[str, float | None] = {}
    default = None
    for line in text.splitlines():
        fields = line.split()
        if len(fields) != 2:
            continue
        name, limit = fields
        if name.endswith("*"):
            name = name.rstrip("*")
            default = name
        try:
            limits[name] = slurm_minutes(limit)
        except ValueError:
            continue
    return Partitions(limits, default)


def _wall(text: str) -> float | None:
    return slurm_minutes(text) if text.strip() else None


def parse_wall_limits(associations: str, qos: str) -> tuple[dict[str, float | None], list[str]]:
    """The tightest MaxWall per partition, and the QOS lists that were left out.

    ``associations``: ``sacctmgr -nP show assoc where user=USER
    format=Partition,MaxWall,QOS``; ``qos``: ``sacctmgr -nP show qos
    format=Name,MaxWall``. An association's QOS MaxWall counts only when it
    has one QOS: with several, a job's QOS is its own choice (``--qos``), so
    those lists are returned for the note instead of guessed.
    """
    qos_wall: dict[str, float | None] = {}
    for line in qos.splitlines():
        parts = line.split("|")
        if len(parts) >= 2 and parts[0]:
            qos_wall[parts[0]] = _wall(parts[1])
    walls: dict[str, float | None] = {}
    several: list[str] = []
    for line in associations.splitlines():
        parts = line.split("|")
        if len(parts) < 3:
            continue
        partition, wall, names = parts[0], _wall(parts[1]), [n for n in parts[2].split(",") if n]
        if len(names) == 1:
            wall = _tightest(wall, qos_wall.get(names[0]))
        elif names:
            several.append(",".join(names))
        if wall is not None:
            walls[partition] = _tightest(walls.get(partition), wall)
    return walls, several


def _answer(command: list[str], run: Any) -> str | None:
    try:
        answer = run(command, capture_output=True, text=True, timeout=30, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return answer.stdout if answer.returncode == 0 else None


def read_wall_limits(
    run: Any = subprocess.run, user: str | None = None
) -> tuple[dict[str, float | None], str]:
    """The user's MaxWall per partition from ``sacctmgr``, and a note of where it came from."""
    if shutil.which("sacctmgr") is None:
        return {}, "QOS and association MaxWall not read (no sacctmgr here)"
    user = user or getpass.getuser()
    associations = _answer(
        ["sacctmgr", "-nP", "show", "assoc", f"where user={user}", "format=Partition,MaxWall,QOS"],
        run,
    )
    qos = _answer(["sacctmgr", "-nP", "show", "qos", "format=Name,MaxWall"], run)
    if associations is None or qos is None:
        return {}, "QOS and association MaxWall not read (sacctmgr did not answer)"
    walls, several = parse_wall_limits(associations, qos)
    shown = ", ".join(f"{name or 'every partition'} {limit:g} min" for name, limit in walls.items())
    note = f"sacctmgr MaxWall for {user}: {shown or 'none'}"
    if several:
        note += f" (the QOS of {'; '.join(several)} not counted: a job picks one with --qos)"
    return walls, note


def read_partitions(run: Any = subprocess.run) -> Partitions | None:
    """The partitions from ``sinfo`` and MaxWalls from ``sacctmgr``; None without ``sinfo``."""
    if shutil.which("sinfo") is None:
        return None
    text = _answer(["sinfo", "-h", "-o", "%P %l"], run)
    if text is None:
        return None
    partitions = parse_sinfo(text)
    if not partitions.max_minutes:
        return None
    walls, note = read_wall_limits(run)
    return Partitions(partitions.max_minutes, partitions.default, walls, note)
