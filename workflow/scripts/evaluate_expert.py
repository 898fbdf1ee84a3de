"""Evaluate an object's selected expert as students are, and at the reference and the
paper's physics; see cpd.experts.scores.evaluate_expert."""

import json
from pathlib import Path

from cpd.store.cache import run_cached
from cpd.store.provenance import log_to

log_to(snakemake.log[0])


def compute() -> None:
    # Imported here: a job restored from the cache never pays for torch or the simulator.
    import torch

    from cpd.config import EvalConfig, PhysicsConfig
    from cpd.experts.scores import evaluate_expert, write_expert_scores
    from cpd.seeds import expert_evaluation_seed
    from cpd.store.provenance import make_provenance, write_json

    torch.set_num_threads(1)
    object_name = snakemake.wildcards.object
    eval_config = EvalConfig.from_dict(snakemake.params.eval)
    physics = PhysicsConfig.from_dict(snakemake.params.physics)
    seed = expert_evaluation_seed(eval_config.seed)
    stats = evaluate_expert(snakemake.input.model, object_name, eval_config.episodes, seed, physics)
    measured = {physics: stats}
    for other in (physics.reference(), physics.paper_physics()):
        if other not in measured:
            measured[other] = evaluate_expert(
                snakemake.input.model, object_name, eval_config.episodes, seed, other
            )
    reference_stats = measured[physics.reference()]
    paper_stats = measured[physics.paper_physics()]
    write_expert_scores(
        snakemake.output.scores, object_name, stats, reference_stats, seed, paper_stats
    )
    provenance = make_provenance(
        "evaluate_expert",
        {"object": object_name, "eval": snakemake.params.eval, "physics": snakemake.params.physics},
        snakemake.params.code,
        seed=seed,
        inputs=[snakemake.input.model, snakemake.input.selection],
        at=snakemake.output.meta,
    )
    selection = json.loads(Path(snakemake.input.selection).read_text())
    write_json(
        snakemake.output.meta,
        {
            "expert_seed": selection["seed"],
            "summary": stats.summary(),
            "reference_summary": reference_stats.summary(),
            "paper_physics_summary": paper_stats.summary(),
            "provenance": provenance.to_dict(),
        },
    )


run_cached(snakemake, compute)
