"""The selected experts at both physics beside the paper's, with their training time;
see cpd.results.experts_table."""

from cpd.results.experts_table import expert_row, experts_table, readable
from cpd.results.html import write_html
from cpd.results.paper import load_paper, paper_expert_level
from cpd.results.tables import write_csv, write_markdown
from cpd.store.provenance import log_to, write_table_provenance

log_to(snakemake.log[0])
stream = snakemake.params.stream
seeds = len(snakemake.params.seeds)
paper = paper_expert_level(load_paper())
rows = [
    expert_row(
        name,
        snakemake.input.selections[k],
        snakemake.input.scores[k],
        snakemake.input.metas[k * seeds : (k + 1) * seeds],
        snakemake.input.timings[k * seeds : (k + 1) * seeds],
        paper[name],
        snakemake.params.recipes[name],
    )
    for k, name in enumerate(stream)
]
table = experts_table(rows)
output = snakemake.output
title = (
    "Experts (degrees): three physics, upright, the paper's level, training time"
    f" (scale: {snakemake.params.scale})"
)
write_csv(table, output.table)
write_markdown(readable(table), output.markdown, title=title)
write_table_provenance(
    output.provenance,
    "table_experts",
    {
        "stream": stream,
        "seeds": snakemake.params.seeds,
        "scale": snakemake.params.scale,
        "recipes": snakemake.params.recipes,
    },
    snakemake.params.code,
    [path for path in snakemake.input if path],
)
write_html(output.markdown, output.html, title)
