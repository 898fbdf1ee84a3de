"""Table II: Naive and Cumulative score matrices with the experts' row; see
cpd.tables.baselines_table."""

from cpd.continual import read_expert_score, read_stream_scores
from cpd.provenance import log_to
from cpd.tables import baselines_table, baselines_table_long, write_csv, write_markdown

log_to(snakemake.log[0])
stream = snakemake.params.stream
scores = {
    strategy: [read_stream_scores(path, stream) for path in snakemake.input[strategy]]
    for strategy in snakemake.params.strategies
}
experts = {
    name: read_expert_score(path)
    for name, path in zip(stream, snakemake.input.experts, strict=True)
}
output = snakemake.output
table = baselines_table(scores, experts, stream)
write_csv(table, output.table)
write_markdown(table, output.markdown)
write_csv(baselines_table_long(scores, stream), output.long)
