"""One continual-distillation run (strategy, M, loss, run); see cpd.distill.run.run_stream."""

from pathlib import Path

from cpd.store.cache import run_cached
from cpd.store.provenance import log_to

log_to(snakemake.log[0])


def compute() -> None:
    # Imported here: a job restored from the cache never pays for torch or the simulator.
    import torch

    from cpd.config import EvalConfig, PhysicsConfig
    from cpd.distill.run import FirstExperience, distill_config_for, run_stream

    torch.set_num_threads(1)
    params = snakemake.params
    memory_size = None if params.memory_size is None else int(params.memory_size)
    loss = snakemake.wildcards.loss
    inputs = snakemake.input
    first = (
        FirstExperience.load(inputs.first_record, inputs.first_student)
        if hasattr(inputs, "first_record")  # only for the strategies that share it
        else None
    )
    run_stream(
        snakemake.input.demos,
        params.strategy,
        memory_size,
        loss,
        int(snakemake.wildcards.run),
        distill_config_for(params.strategy, loss, params.distill),
        EvalConfig.from_dict(params.eval),
        PhysicsConfig.from_dict(params.physics),
        Path(snakemake.output.scores).parent,
        code=params.code,
        first=first,
    )


run_cached(snakemake, compute)
