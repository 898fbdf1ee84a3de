"""A continual run's stream: its demonstrations loaded, checked and put in order.

Apart from ``cpd.distill.run`` so that what a run trains on (and every check that refuses
a stream before any training) reads in one place: one object per experience, equal
episode counts (M is a share of one demonstration), shapes that match today's simulator.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import gymnasium as gym

from cpd.config import PhysicsConfig
from cpd.demos.format import Demonstrations, load_checked_demos
from cpd.distill.scores import JOINT, JOINT_EXPERIENCE
from cpd.distill.strategies import concatenate_experiences
from cpd.sim.evaluate import make_env


@dataclass(frozen=True)
class Stream:
    """What a run distils: ``experiences`` in training order (Joint: one, all of them
    concatenated), the stream's ``objects`` (every evaluation scores each), the spaces."""

    experiences: tuple[Demonstrations, ...]
    objects: tuple[str, ...]
    demo_episodes: Mapping[str, int]  # episodes of each demonstration file
    observation_space: gym.spaces.Box
    action_space: gym.spaces.Box

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(e.object_name for e in self.experiences)

    def episodes_per_demo(self) -> int:
        """Episodes per demonstration, equal across the stream: a memory size M is a share
        of one, so a replay run refuses a stream whose demonstrations differ."""
        if len(set(self.demo_episodes.values())) != 1:
            raise ValueError(
                "every demonstration of a stream must have the same number of episodes, since"
                f" the memory size is a share of one: {dict(self.demo_episodes)}"
            )
        return next(iter(self.demo_episodes.values()))


def load_stream(
    demo_paths: Sequence[str | os.PathLike[str]], strategy: str, physics: PhysicsConfig
) -> Stream:
    """The demonstrations at ``demo_paths`` (stream order), checked, as ``strategy`` sees them."""
    demos = [load_checked_demos(path) for path in demo_paths]
    objects = _objects(demos, demo_paths)
    observation_space, action_space = _spaces(objects[0], physics)
    _check_shapes(demos, demo_paths, observation_space, action_space)
    experiences = (
        (concatenate_experiences(demos, JOINT_EXPERIENCE),) if strategy == JOINT else tuple(demos)
    )
    episodes = {str(path): e.n_episodes for e, path in zip(demos, demo_paths, strict=True)}
    return Stream(experiences, objects, episodes, observation_space, action_space)


def _objects(
    demos: Sequence[Demonstrations], demo_paths: Sequence[str | os.PathLike[str]]
) -> tuple[str, ...]:
    if not demos:
        raise ValueError("run_stream needs at least one demonstration file")
    objects = tuple(e.object_name for e in demos)
    if len(set(objects)) != len(objects):
        described = ", ".join(f"{p} ({o})" for p, o in zip(demo_paths, objects, strict=True))
        raise ValueError(f"each object may appear once in a stream, got {described}")
    return objects


def _spaces(object_name: str, physics: PhysicsConfig) -> tuple[gym.spaces.Box, gym.spaces.Box]:
    """The task's spaces (the same for every object: the one-hot spans the whole catalog)."""
    env = make_env(object_name, physics)
    try:
        return env.observation_space, env.action_space
    finally:
        env.close()


def _check_shapes(
    demos: Sequence[Demonstrations],
    demo_paths: Sequence[str | os.PathLike[str]],
    observation_space: gym.spaces.Box,
    action_space: gym.spaces.Box,
) -> None:
    for path, experience in zip(demo_paths, demos, strict=True):
        obs_dim, act_dim = experience.obs.shape[1], experience.actions.shape[1]
        if (obs_dim,) != observation_space.shape or (act_dim,) != action_space.shape:
            raise ValueError(
                f"{path}: observations of size {obs_dim} and actions of size {act_dim}, "
                f"the simulator has {observation_space.shape} and {action_space.shape}; "
                "resample the demonstrations with the current simulator"
            )
