"""Train one PPO expert (object, seed); see cpd.experts.train.train_expert."""

from pathlib import Path

from cpd.store.cache import run_cached
from cpd.store.provenance import log_to

log_to(snakemake.log[0])


def compute() -> None:
    # Imported here: a job restored from the cache never pays for torch or the simulator.
    from cpd.config import PhysicsConfig, PPOConfig
    from cpd.experts.train import ExpertFiles, train_expert
    from cpd.store.provenance import make_provenance

    object_name, seed = snakemake.wildcards.object, int(snakemake.wildcards.seed)
    params = snakemake.params
    train_expert(
        object_name,
        seed,
        PPOConfig.from_dict(params.ppo),
        PhysicsConfig.from_dict(params.physics),
        ExpertFiles(**{name: Path(path) for name, path in snakemake.output.items()}),
        Path(params.checkpoint_dir),
        make_provenance(
            "train_expert",
            {"object": object_name, "ppo": params.ppo, "physics": params.physics},
            params.code,
            seed=seed,
        ),
    )


run_cached(snakemake, compute)
