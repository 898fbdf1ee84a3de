"""Table III for one memory size, its long form and the continual-learning metrics;
see cpd.results.tables.cpd_table and cpd.results.tables.metrics_table."""

from cpd.distill.scores import read_score_runs
from cpd.experts.scores import read_expert_scores
from cpd.results.html import write_html
from cpd.results.tables import cpd_table, cpd_table_long, metrics_table, write_csv, write_markdown
from cpd.store.provenance import log_to, write_table_provenance

log_to(snakemake.log[0])
stream = snakemake.params.stream
scores = read_score_runs({s: snakemake.input[s] for s in snakemake.params.strategies}, stream)
experts = read_expert_scores(stream, snakemake.input.experts)
output = snakemake.output
scale = f" (scale: {snakemake.params.scale})"
M = snakemake.wildcards.M
table = cpd_table(scores, stream)
write_csv(table, output.table)
write_markdown(table, output.markdown, title=f"Table III, M = {M}{scale}")
write_csv(cpd_table_long(scores, stream), output.long)
metrics = metrics_table(scores, stream, experts)
write_csv(metrics, output.metrics)
write_markdown(metrics, output.metrics_markdown, title=f"Metrics, M = {M}{scale}")
write_table_provenance(
    output.provenance,
    "table_cpd",
    {
        "strategies": snakemake.params.strategies,
        "stream": snakemake.params.stream,
        "loss": snakemake.params.loss,
        "scale": snakemake.params.scale,
    },
    snakemake.params.code,
    [path for path in snakemake.input if path],
)
write_html(output.markdown, output.html, f"Table III, M = {M}{scale}")
write_html(output.metrics_markdown, output.metrics_html, f"Metrics, M = {M}{scale}")
