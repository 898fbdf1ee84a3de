"""cpd.sim against the authors' recorded rollouts, per object, substep and reset mode.

For each (object, substep) of tests/fixtures/oracle_rollouts.json and each of
our reset modes: the largest |yaw difference| over all steps of the five action
sequences, and at the episode's end, beside the authors' own chaos (their end
yaw from a start perturbed by 1e-9). ``settle`` is the authors' reset, so it
should agree to the fixture's rounding; ``snapshot`` restores a saved state
and leaves their rollouts after a few steps for some objects.

    python benchmarks/oracle_table.py [--objects cube rect]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

import cpd.sim

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from test_oracle import CASES, actions  # the fixture and its own action sequences


def worst_differences(name: str, dt: float, reset_mode: str) -> tuple[float, float, str]:
    """Largest |ours - theirs| (degrees) over every step, at the end, and that end's sequence."""
    env = gym.make(cpd.sim.ENV_ID, object=name, bullet_time_step=dt, reset_mode=reset_mode)
    worst_step, worst_end, worst_sequence = 0.0, 0.0, ""
    for case in (c for c in CASES if c["object"] == name and c["bullet_time_step"] == dt):
        env.reset(seed=0)
        ours = np.array([env.step(a)[4]["score"] for a in actions(case["sequence"])])
        diff = np.abs(ours - np.array(case["yaw_deg"]))
        worst_step = max(worst_step, float(diff.max()))
        if diff[-1] >= worst_end:
            worst_end, worst_sequence = float(diff[-1]), case["sequence"]
    env.close()
    return worst_step, worst_end, worst_sequence


def own_spread(name: str, dt: float) -> float:
    """The authors' largest end-yaw change under a 1e-9 start perturbation."""
    return max(
        abs(c["yaw_deg"][-1] - c["yaw_deg_perturbed"][-1])
        for c in CASES
        if c["object"] == name and c["bullet_time_step"] == dt
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", nargs="+", default=list(cpd.sim.OBJECT_NAMES))
    args = parser.parse_args()
    print(
        "| object | dt | settle: max over steps | snapshot: max over steps "
        "| snapshot: worst end (sequence) | authors' 1e-9 spread at the end |"
    )
    print("| --- | --- | ---: | ---: | ---: | ---: |")
    for dt in (0.0004, 0.0002):
        for name in args.objects:
            settle = worst_differences(name, dt, "settle")
            snapshot = worst_differences(name, dt, "snapshot")
            print(
                f"| {name} | {dt} | {settle[0]:.1e} | {snapshot[0]:.2f} "
                f"| {snapshot[1]:.2f} ({snapshot[2]}) | {own_spread(name, dt):.2f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
