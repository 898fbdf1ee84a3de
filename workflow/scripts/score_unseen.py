"""Experts and final students on objects never in the stream; see cpd.results.unseen."""

from cpd.store.cache import run_cached
from cpd.store.provenance import log_to

log_to(snakemake.log[0])


def compute() -> None:
    # Imported here: a job restored from the cache never pays for torch or the simulator.
    import torch

    from cpd.config import EvalConfig, PhysicsConfig
    from cpd.results.html import write_html
    from cpd.results.tables import write_csv, write_markdown
    from cpd.results.unseen import score_unseen
    from cpd.seeds import expert_evaluation_seed

    torch.set_num_threads(1)
    eval_config = EvalConfig.from_dict(snakemake.params.eval)
    policies = {
        label: snakemake.input[label.replace("-", "_")] for label in snakemake.params.policies
    }
    table = score_unseen(
        policies,
        snakemake.params.objects,
        PhysicsConfig.from_dict(snakemake.params.physics),
        eval_config.episodes,
        expert_evaluation_seed(eval_config.seed),
    )
    write_csv(table, snakemake.output.table)
    title = f"Unseen objects (scale: {snakemake.params.scale})"
    write_markdown(table, snakemake.output.markdown, title=title)
    write_html(snakemake.output.markdown, snakemake.output.html, title)


run_cached(snakemake, compute)
