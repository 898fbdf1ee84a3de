"""Choose an object's expert among its seeds' best checkpoints; see cpd.experts.select."""

from cpd.store.cache import run_cached
from cpd.store.provenance import log_to

log_to(snakemake.log[0])


def compute() -> None:
    # Imported here: a job restored from the cache never pays for torch or the simulator.
    import torch

    from cpd.config import DemosConfig, EvalConfig, PhysicsConfig, SelectionConfig
    from cpd.experts.select import check_starts_apart, select_expert
    from cpd.store.inputs import check_model_archive
    from cpd.store.provenance import atomic_path, make_provenance, write_json

    torch.set_num_threads(1)
    params = snakemake.params
    seeds, object_name = params.seeds, snakemake.wildcards.object
    settings = SelectionConfig.from_dict(params.selection)
    evaluation = EvalConfig.from_dict(params.eval)
    demos = DemosConfig.from_dict(params.demos)
    check_starts_apart(
        evaluation.seed,
        settings.episodes,
        evaluation.episodes,
        range(demos.seed, demos.seed + demos.episodes),
    )
    # A checked read: a corrupt archive (say, restored from a bad cache entry) is set
    # aside with its entry here, where its producer can rebuild it, not downstream.
    for tops in snakemake.input.tops:
        check_model_archive(tops, "train_expert")
    selection, model = select_expert(
        object_name,
        dict(zip(seeds, snakemake.input.tops, strict=True)),
        PhysicsConfig.from_dict(params.physics),
        settings.episodes,
        evaluation.seed,
    )
    with atomic_path(snakemake.output.model) as tmp:
        tmp.write_bytes(model)
    provenance = make_provenance(
        "select_expert",
        {
            "object": object_name,
            "seeds": seeds,
            "selection": params.selection,
            "physics": params.physics,
            "eval_seed": evaluation.seed,
        },
        params.code,
        inputs=list(snakemake.input.tops),
        at=snakemake.output.selection,
    )
    write_json(
        snakemake.output.selection, {**selection.to_dict(), "provenance": provenance.to_dict()}
    )


run_cached(snakemake, compute)
