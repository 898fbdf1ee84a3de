"""Table II: Naive and Cumulative score matrices with the experts' row; see
cpd.results.tables.baselines_table."""

from cpd.distill.scores import read_score_runs
from cpd.experts.scores import read_expert_scores
from cpd.results.html import write_html
from cpd.results.tables import baselines_table, baselines_table_long, write_csv, write_markdown
from cpd.store.provenance import log_to, write_table_provenance

log_to(snakemake.log[0])
stream = snakemake.params.stream
scores = read_score_runs({s: snakemake.input[s] for s in snakemake.params.strategies}, stream)
experts = read_expert_scores(stream, snakemake.input.experts)
output = snakemake.output
title = f"Table II: Naive and Cumulative (scale: {snakemake.params.scale})"
table = baselines_table(scores, experts, stream)
write_csv(table, output.table)
write_markdown(table, output.markdown, title=title)
write_csv(baselines_table_long(scores, stream), output.long)
write_table_provenance(
    output.provenance,
    "table_baselines",
    {
        "strategies": snakemake.params.strategies,
        "stream": snakemake.params.stream,
        "scale": snakemake.params.scale,
    },
    snakemake.params.code,
    [path for path in snakemake.input if path],
)
write_html(output.markdown, output.html, title)
