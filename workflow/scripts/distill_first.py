"""The first experience shared by a (loss, run)'s runs; see cpd.distill.run.run_first_experience."""

from pathlib import Path

from cpd.store.cache import run_cached
from cpd.store.provenance import log_to

log_to(snakemake.log[0])


def compute() -> None:
    # Imported here: a job restored from the cache never pays for torch or the simulator.
    import torch

    from cpd.config import EvalConfig, PhysicsConfig
    from cpd.distill.run import distill_config_for, run_first_experience
    from cpd.distill.settings import FIRST_STRATEGY

    torch.set_num_threads(1)
    params = snakemake.params
    loss = snakemake.wildcards.loss
    run_first_experience(
        snakemake.input.demos,
        loss,
        int(snakemake.wildcards.run),
        distill_config_for(FIRST_STRATEGY, loss, params.distill),
        EvalConfig.from_dict(params.eval),
        PhysicsConfig.from_dict(params.physics),
        Path(snakemake.output.first_record).parent,
        code=params.code,
    )


run_cached(snakemake, compute)
