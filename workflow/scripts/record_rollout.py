"""Record one rollout of a policy on an object as a rerun file; see cpd.recordings.record."""

from cpd.store.cache import run_cached
from cpd.store.provenance import log_to

log_to(snakemake.log[0])


def compute() -> None:
    # Imported here: a job restored from the cache never pays for torch or the simulator.
    import torch

    from cpd.config import PhysicsConfig, RecordConfig
    from cpd.recordings.record import record_rollout

    torch.set_num_threads(1)
    record_rollout(
        snakemake.input.model,
        snakemake.wildcards.object,
        snakemake.output[0],
        **PhysicsConfig.from_dict(snakemake.params.physics).env_kwargs(),
        seed=RecordConfig.from_dict(snakemake.params.record).seed,
        name=f"{snakemake.wildcards.policy} on {snakemake.wildcards.object}",
    )


run_cached(snakemake, compute)
