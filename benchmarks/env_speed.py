"""Simulator speed against the bare-physics floor, and what faster presets cost.

Part 1, per object, substep and reset mode: env steps/s, reset time, seconds
per episode (reset + 100 steps of fixed random actions), the floor and
floor / episode (the settle of a ``settle`` reset is physics, so it counts). The
floor is the time spent inside ``stepSimulation`` during that very episode (same
scene, same contacts): stepping a scene without its spring torques lets the
fingers sag into other contacts, which is not the same work.
Part 2, physics presets (substep, solver iterations): speed gain and the change
of the open-loop scripted scores. Each time is the best of ``--repeats`` runs,
the usual defence against a busy machine.

    python benchmarks/env_speed.py [--repeats 5] [--objects cube rect]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import cpd.sim
from cpd.sim.bullet import pybullet as p
from cpd.sim.scripted import SCRIPTS

PRESETS = {
    "reference (dt 0.0004)": {"bullet_time_step": 0.0004},
    "dt 0.0005": {"bullet_time_step": 0.0005},
    "dt 0.001": {"bullet_time_step": 0.001},
    "dt 0.0004, 20 solver iterations": {"bullet_time_step": 0.0004, "solver_iterations": 20},
    "dt 0.0004, 10 solver iterations": {"bullet_time_step": 0.0004, "solver_iterations": 10},
    "dt 0.001, 20 solver iterations": {"bullet_time_step": 0.001, "solver_iterations": 20},
}


def best_of(repeats: int, fn) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


class PhysicsClock:
    """Accumulates the time spent in ``pybullet.stepSimulation`` while active."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self._step = p.stepSimulation

    def __enter__(self) -> PhysicsClock:
        def timed_step(*args, **kwargs):
            start = time.perf_counter()
            result = self._step(*args, **kwargs)
            self.seconds += time.perf_counter() - start
            return result

        p.stepSimulation = timed_step
        return self

    def __exit__(self, *exc) -> None:
        p.stepSimulation = self._step


def episode_timing(name: str, dt: float, repeats: int, reset_mode: str) -> dict[str, float]:
    env = gym.make(cpd.sim.ENV_ID, object=name, bullet_time_step=dt, reset_mode=reset_mode)
    actions = np.random.default_rng(0).uniform(-1, 1, (100, 8)).astype(np.float32)
    env.reset(seed=0)  # a snapshot reset settles (and snapshots) on its first call only
    best = {"episode_s": np.inf, "floor_s": np.inf, "steps_s": np.inf, "reset_s": np.inf}
    for _ in range(repeats):
        with PhysicsClock() as clock:
            start = time.perf_counter()
            env.reset(seed=0)
            reset_done = time.perf_counter()
            for action in actions:
                env.step(action)
            end = time.perf_counter()
        episode_s = end - start
        if episode_s < best["episode_s"]:
            best = {
                "episode_s": episode_s,
                "floor_s": clock.seconds,
                "steps_s": end - reset_done,
                "reset_s": reset_done - start,
            }
    env.close()
    return {
        "steps_per_s": 100 / best["steps_s"],
        "reset_ms": 1000 * best["reset_s"],
        "episode_s": best["episode_s"],
        "floor_s": best["floor_s"],
        "ratio": best["floor_s"] / best["episode_s"],
    }


def scripted_scores(name: str, preset: dict) -> dict[str, float]:
    env = gym.make(cpd.sim.ENV_ID, object=name, **preset)
    scores = {}
    for script, make_actions in SCRIPTS.items():
        env.reset(seed=0)
        info = {"score": 0.0}
        for action in make_actions():
            _, _, terminated, _, info = env.step(action)
            if terminated:
                break
        scores[script] = info["score"]
    env.close()
    return scores


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--objects", nargs="+", default=list(cpd.sim.OBJECT_NAMES))
    args = parser.parse_args()

    print(f"## Speed against the physics floor (best of {args.repeats})")
    print("| object | dt | reset | env steps/s | reset ms | s/episode | floor s | floor/episode |")
    print("|---|---|---|---|---|---|---|---|")
    for dt in (0.0004, 0.0002):
        for name in args.objects:
            for mode in cpd.sim.env.RESET_MODES:
                t = episode_timing(name, dt, args.repeats, mode)
                print(
                    f"| {name} | {dt} | {mode} | {t['steps_per_s']:.0f} | {t['reset_ms']:.2f} | "
                    f"{t['episode_s']:.3f} | {t['floor_s']:.3f} | {t['ratio']:.2f} |"
                )

    print("\n## Physics presets: episode time and open-loop scores (degrees)")
    scripts = list(SCRIPTS)
    header = " | ".join(f"{s} {o}" for o in args.objects for s in scripts)
    print(f"| preset | s/episode (cube) | speed-up | {header} |")
    print("|---" * (3 + len(scripts) * len(args.objects)) + "|")
    base_time = None
    base_scores: dict[str, dict[str, float]] = {}
    for label, preset in PRESETS.items():
        env = gym.make(cpd.sim.ENV_ID, object="cube", **preset)
        env.reset(seed=0)
        actions = np.random.default_rng(0).uniform(-1, 1, (100, 8)).astype(np.float32)

        def episode(env=env, actions=actions) -> None:
            env.reset(seed=0)
            for action in actions:
                env.step(action)

        seconds = best_of(args.repeats, episode)
        env.close()
        base_time = base_time or seconds
        cells = []
        for name in args.objects:
            scores = scripted_scores(name, preset)
            base = base_scores.setdefault(name, scores)
            for script in scripts:
                change = scores[script] - base[script]
                cells.append(f"{scores[script]:.1f} ({change:+.1f})")
        print(f"| {label} | {seconds:.3f} | {base_time / seconds:.2f}x | {' | '.join(cells)} |")


if __name__ == "__main__":
    main()
