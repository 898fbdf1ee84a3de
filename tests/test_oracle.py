"""cpd.sim against the authors' own environment (SoMo/SoMoGym), recorded as a fixture.

tests/fixtures/oracle_rollouts.json holds the authors' yaw after every step of
open-loop rollouts (5 objects, 5 action sequences, substeps 0.0004 and 0.0002
s), each from their own reset (rebuild and 0.5 s settle), and their own chaos:
the same rollout from a start perturbed by 1e-9. Its ``meta`` names the
commits and the recording procedure (kept outside this repository).
"""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import cpd.sim

FIXTURE = Path(__file__).parent / "fixtures" / "oracle_rollouts.json"
CASES = json.loads(FIXTURE.read_text())["cases"]
TOLERANCE_DEG = 0.5


def actions(sequence: str) -> np.ndarray:
    """The fixture's action sequences (meta.actions), float64 then float32."""
    t = np.arange(100, dtype=np.float64)[:, None]
    pattern = {
        "held": np.tile([-0.5, 0.3], 4) * np.ones_like(t),
        "grip_turn": 0.8 * np.tile([-1.0, 1.0], 4) * np.ones_like(t),
        "random": np.random.default_rng(0).uniform(-1, 1, (100, 8)),
        "slow_gait": 0.8
        * np.tile(np.hstack([np.sin(2 * np.pi * t / 50), np.cos(2 * np.pi * t / 50)]), 4),
        "fast_alternation": np.where(t % 2 == 0, 0.9, -0.9) * np.ones(8),
    }[sequence]
    return pattern.astype(np.float32)


def test_fixture_covers_every_object_sequence_and_substep() -> None:
    keys = {(c["object"], c["bullet_time_step"], c["sequence"]) for c in CASES}
    assert len(keys) == len(CASES) == 5 * 2 * 5
    assert {k[0] for k in keys} == set(cpd.sim.OBJECT_NAMES)


@pytest.mark.slow
@pytest.mark.parametrize("dt", [0.0004, 0.0002])
@pytest.mark.parametrize("name", cpd.sim.OBJECT_NAMES)
def test_rollouts_equal_the_authors(name: str, dt: float) -> None:
    """One env per (object, dt), its rollouts in sequence: each equals the authors'."""
    env = gym.make(cpd.sim.ENV_ID, object=name, bullet_time_step=dt)
    worst = {}
    for case in (c for c in CASES if c["object"] == name and c["bullet_time_step"] == dt):
        env.reset(seed=0)
        ours = [env.step(a)[4]["score"] for a in actions(case["sequence"])]
        oracle = np.array(case["yaw_deg"])
        worst[case["sequence"]] = float(np.max(np.abs(np.array(ours) - oracle)))
        assert abs(ours[-1] - oracle[-1]) <= TOLERANCE_DEG, (case["sequence"], ours[-1], oracle[-1])
    env.close()
    # Far inside the authors' own chaos: the fixture rounds to 1e-6 deg.
    assert max(worst.values()) < 1e-4, worst
