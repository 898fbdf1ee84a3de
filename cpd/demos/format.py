"""Expert demonstrations on disk: the HDF5 format and checked loading (the in-memory
record, ``Demonstrations``, is ``cpd.demos.record``'s).

The HDF5 layout follows robomimic's spirit and lives in this module only
(``cpd.demos.sample`` fills it)::

    /                       attrs: provenance..., format_version, object
    /data/demo_{i}/         attrs: return, score (degrees), seed, length
        obs                 (T_i, obs_dim) float32
        actions             (T_i, act_dim) float32, the sampled (unclipped) expert action
        action_mean         (T_i, act_dim) float32, the expert Gaussian's mean
        action_log_std      (T_i, act_dim) float32, the expert Gaussian's log-std
        rewards             (T_i,) float32
        terminated          (T_i,) bool, derived from episode ends (see ``step_flags``)
        truncated           (T_i,) bool, derived from episode ends (see ``step_flags``)
    /episodes/              return (n,) float64, score (n,) float64, length (n,) int64,
                            seed (n,) int64

Episode ``i`` is reset with seed ``provenance["seed"] + i``.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from cpd.demos.record import Demonstrations
from cpd.store.inputs import check_readable, quarantine
from cpd.store.provenance import atomic_path

logger = logging.getLogger(__name__)

FORMAT_VERSION = 1
"""Version of the HDF5 layout written by ``write_demos``; ``load_demos`` reads only this."""

_STEP_NDIM = {
    "obs": 2,
    "actions": 2,
    "action_mean": 2,
    "action_log_std": 2,
    "rewards": 1,
    "terminated": 1,
    "truncated": 1,
}
_STEP_DATASETS = tuple(_STEP_NDIM)
_EPISODE_DATASETS = ("return", "score", "length", "seed")
_RESERVED_ATTRS = ("format_version", "object")
_GZIP_LEVEL = 4


class DemoFormatError(ValueError):
    """A file is not a readable demonstration file of this ``FORMAT_VERSION``."""


def write_demos(
    path: str | os.PathLike[str],
    demos: Demonstrations,
    provenance: Mapping[str, str | int | float],
    *,
    max_episode_steps: int | None = None,
) -> None:
    """Write ``demos`` as HDF5 at ``path``, atomically (temporary name, then rename).

    ``provenance`` becomes root attributes, next to ``format_version`` and
    ``object``; it must hold the sampling ``seed`` (int), from which episode
    ``i``'s seed ``seed + i`` is recorded. ``max_episode_steps`` sets how the
    terminated/truncated flags are derived (see ``Demonstrations.step_flags``).
    """
    _check_provenance(provenance)
    _check_demos(demos)
    seed = int(provenance["seed"])
    lengths = demos.episode_length
    terminated, truncated = demos.step_flags(max_episode_steps)
    step_arrays = {
        "obs": demos.obs.astype(np.float32, copy=False),
        "actions": demos.actions.astype(np.float32, copy=False),
        "action_mean": demos.action_mean.astype(np.float32, copy=False),
        "action_log_std": demos.action_log_std.astype(np.float32, copy=False),
        "rewards": demos.rewards.astype(np.float32, copy=False),
        "terminated": terminated,
        "truncated": truncated,
    }
    bounds = np.concatenate([[0], np.cumsum(lengths)])
    episode_seeds = seed + np.arange(demos.n_episodes, dtype=np.int64)
    with atomic_path(path) as tmp_path, h5py.File(tmp_path, "w") as f:
        for key, value in provenance.items():
            f.attrs[key] = value
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["object"] = demos.object_name
        data = f.create_group("data")
        for i in range(demos.n_episodes):
            group = data.create_group(f"demo_{i}")
            for name, array in step_arrays.items():
                _create_dataset(group, name, array[bounds[i] : bounds[i + 1]])
            group.attrs["return"] = float(demos.episode_return[i])
            group.attrs["score"] = float(demos.episode_score[i])
            group.attrs["seed"] = int(episode_seeds[i])
            group.attrs["length"] = int(lengths[i])
        episodes = f.create_group("episodes")
        _create_dataset(episodes, "return", demos.episode_return.astype(np.float64))
        _create_dataset(episodes, "score", demos.episode_score.astype(np.float64))
        _create_dataset(episodes, "length", lengths)
        _create_dataset(episodes, "seed", episode_seeds)


def _create_dataset(group: h5py.Group, name: str, array: np.ndarray) -> None:
    group.create_dataset(
        name, data=array, chunks=True, compression="gzip", compression_opts=_GZIP_LEVEL
    )


def _check_provenance(provenance: Mapping[str, str | int | float]) -> None:
    for key, value in provenance.items():
        if key in _RESERVED_ATTRS:
            raise ValueError(f"provenance key {key!r} is reserved; write_demos sets it")
        if isinstance(value, bool) or not isinstance(value, str | int | float):
            raise ValueError(f"provenance[{key!r}] = {value!r}: values must be str, int or float")
    seed = provenance.get("seed")
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ValueError(
            f"provenance must hold the sampling 'seed' as int (episode i used seed + i), "
            f"got {seed!r}"
        )


def _check_demos(demos: Demonstrations) -> None:
    n, n_ep = demos.n_transitions, demos.n_episodes
    if n_ep < 1:
        raise ValueError("demonstrations hold no episode")
    for name in ("actions", "action_mean", "action_log_std", "rewards", "episode"):
        if getattr(demos, name).shape[0] != n:
            raise ValueError(f"demos.{name} has {getattr(demos, name).shape[0]} rows, obs {n}")
    if demos.episode_score.shape != (n_ep,):
        raise ValueError(f"demos.episode_score has shape {demos.episode_score.shape}, ({n_ep},)")
    if np.any(np.diff(demos.episode) < 0) or np.any(demos.episode_length == 0):
        raise ValueError(
            f"demos.episode must be sorted and cover every episode in [0, {n_ep}) "
            "with at least one transition each"
        )


def load_demos(path: str | os.PathLike[str]) -> Demonstrations:
    """Read a file written by ``write_demos``, validating version and layout.

    Raises ``DemoFormatError`` naming the file and the problem for a truncated
    or non-HDF5 file, a foreign HDF5 file, a missing group or dataset, or
    another ``format_version``.
    """
    path = Path(path)
    with _open(path) as f:
        object_name = _check_root(path, f)
        return _read_layout(path, f, object_name)


def read_provenance(path: str | os.PathLike[str]) -> dict[str, str | int | float]:
    """Root attributes of a demonstration file: the provenance, ``format_version``, ``object``."""
    path = Path(path)
    with _open(path) as f:
        _check_root(path, f)
        return {key: _python_value(value) for key, value in f.attrs.items()}


@contextmanager
def _open(path: Path) -> Iterator[h5py.File]:
    """Open ``path`` read-only; HDF5 read errors become ``DemoFormatError``."""
    if not path.is_file():
        raise FileNotFoundError(f"no demonstration file at {path}")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise DemoFormatError(
            f"{path}: not a readable HDF5 file: truncated, corrupt or another format ({exc})"
        ) from exc
    with f:
        try:
            yield f
        except OSError as exc:
            raise DemoFormatError(f"{path}: unreadable data, truncated or corrupt ({exc})") from exc


def _check_root(path: Path, f: h5py.File) -> str:
    """Check version and object attributes; return the object name."""
    if "format_version" not in f.attrs:
        raise DemoFormatError(
            f"{path}: not a cpd demonstration file (no 'format_version' root attribute)"
        )
    version = _python_value(f.attrs["format_version"])
    if version != FORMAT_VERSION:
        raise DemoFormatError(
            f"{path}: format_version {version!r}, this code reads version {FORMAT_VERSION}"
        )
    object_name = f.attrs.get("object")
    if not isinstance(object_name, str):
        raise DemoFormatError(f"{path}: root attribute 'object' missing or not a string")
    return object_name


def _read_layout(path: Path, f: h5py.File, object_name: str) -> Demonstrations:
    for group in ("data", "episodes"):
        if not isinstance(f.get(group), h5py.Group):
            raise DemoFormatError(f"{path}: missing group '/{group}'")
    episodes = {name: _dataset(path, f["episodes"], name)[()] for name in _EPISODE_DATASETS}
    n_episodes = episodes["length"].shape[0]
    if n_episodes == 0:
        raise DemoFormatError(f"{path}: '/episodes/length' lists no episode")
    for name, array in episodes.items():
        if array.shape != (n_episodes,):
            raise DemoFormatError(
                f"{path}: '/episodes/{name}' has shape {array.shape}, expected ({n_episodes},)"
            )
    expected = {f"demo_{i}" for i in range(n_episodes)}
    if set(f["data"].keys()) != expected:
        raise DemoFormatError(
            f"{path}: '/data' holds {len(f['data'])} groups, expected demo_0..demo_"
            f"{n_episodes - 1} to match '/episodes/length'"
        )
    steps: dict[str, list[np.ndarray]] = {name: [] for name in _STEP_DATASETS}
    for i in range(n_episodes):
        group = f["data"][f"demo_{i}"]
        for name in _STEP_DATASETS:
            array = _dataset(path, group, name)[()]
            first = steps[name][0].shape[1:] if steps[name] else array.shape[1:]
            if array.ndim != _STEP_NDIM[name] or array.shape[1:] != first:
                raise DemoFormatError(
                    f"{path}: {group.name}/{name} has shape {array.shape}, expected "
                    f"{_STEP_NDIM[name]} dimensions matching demo_0's"
                )
            if array.shape[0] != episodes["length"][i]:
                raise DemoFormatError(
                    f"{path}: {group.name}/{name} has {array.shape[0]} steps, "
                    f"'/episodes/length' says {episodes['length'][i]}"
                )
            steps[name].append(array)
    arrays = {name: np.concatenate(chunks) for name, chunks in steps.items()}
    return Demonstrations(
        object_name=object_name,
        obs=arrays["obs"].astype(np.float32, copy=False),
        actions=arrays["actions"].astype(np.float32, copy=False),
        action_mean=arrays["action_mean"].astype(np.float32, copy=False),
        action_log_std=arrays["action_log_std"].astype(np.float32, copy=False),
        rewards=arrays["rewards"].astype(np.float32, copy=False),
        episode=np.repeat(np.arange(n_episodes, dtype=np.int64), episodes["length"]),
        episode_return=episodes["return"].astype(np.float64, copy=False),
        episode_score=episodes["score"].astype(np.float64, copy=False),
    )


def _dataset(path: Path, group: h5py.Group, name: str) -> h5py.Dataset:
    dataset = group.get(name)
    if not isinstance(dataset, h5py.Dataset):
        raise DemoFormatError(f"{path}: missing dataset '{group.name}/{name}'")
    return dataset


def _python_value(value: Any) -> Any:
    """HDF5 attribute value as a plain Python scalar (numpy scalars unwrapped)."""
    return value.item() if isinstance(value, np.generic) else value


def load_checked_demos(path: str | os.PathLike[str]) -> Any:
    """Demonstrations from ``path``; a corrupt file is set aside for ``sample_demos``."""
    from cpd.demos.format import DemoFormatError, load_demos

    path = Path(path)
    check_readable(path)
    try:
        return load_demos(path)
    except DemoFormatError as error:
        raise quarantine(path, f"corrupt demonstrations ({error})", "sample_demos") from None
