"""Train one PPO expert (object, seed); see cpd.experts.train.train_expert."""

from pathlib import Path

from cpd.store.cache import run_cached
from cpd.store.provenance import log_to

log_to(snakemake.log[0])


def compute() -> None:
    # Imported here: a job restored from the cache never pays for torch or the simulator.
    from cpd.config import GaitConfig, PhysicsConfig, PPOConfig
    from cpd.experts.gait import read_gait
    from cpd.experts.train import ExpertFiles, Residual, train_expert
    from cpd.store.provenance import make_provenance

    object_name, seed = snakemake.wildcards.object, int(snakemake.wildcards.seed)
    params = snakemake.params
    physics = PhysicsConfig.from_dict(params.physics)
    settings = {
        "object": object_name,
        "method": params.method,
        "ppo": params.ppo,
        "top_k": params.top_k,
    }
    residual, inputs = None, []
    if params.method == "gait_residual":
        gait_config = GaitConfig.from_dict(params.gait)
        gait_path = snakemake.input.gait
        residual = Residual(read_gait(gait_path), physics.gait_clock, gait_config.residual_scale)
        settings["gait"], inputs = params.gait, [gait_path]
    train_expert(
        object_name,
        seed,
        PPOConfig.from_dict(params.ppo),
        physics,
        ExpertFiles(**{name: Path(path) for name, path in snakemake.output.items()}),
        Path(params.checkpoint_dir),
        make_provenance(
            "train_expert",
            {**settings, "physics": params.physics},
            params.code,
            seed,
            inputs,
            at=snakemake.output.meta,
        ),
        residual=residual,
        top_k=int(params.top_k),
    )


run_cached(snakemake, compute)
