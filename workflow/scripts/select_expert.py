"""Choose an object's expert among its seeds; see cpd.experts.select.select_expert."""

import shutil

from cpd.experts.select import select_expert
from cpd.store.inputs import check_model_archive
from cpd.store.provenance import atomic_path, log_to, make_provenance, write_json

log_to(snakemake.log[0])
seeds = snakemake.params.seeds
object_name = snakemake.wildcards.object
selection = select_expert(
    object_name,
    metas=dict(zip(seeds, snakemake.input.metas, strict=True)),
    models=dict(zip(seeds, snakemake.input.models, strict=True)),
)
chosen_model = snakemake.input.models[seeds.index(selection.seed)]
# A checked read: a corrupt model (say, restored from a bad cache entry) is set
# aside with its entry here, where its producer can rebuild it, not downstream.
check_model_archive(chosen_model, "train_expert")
with atomic_path(snakemake.output.model) as tmp:
    shutil.copyfile(chosen_model, tmp)
provenance = make_provenance(
    "select_expert",
    {"object": object_name, "seeds": seeds},
    snakemake.params.code,
    inputs=[*snakemake.input.metas, *snakemake.input.models],
)
write_json(snakemake.output.selection, {**selection.to_dict(), "provenance": provenance.to_dict()})
