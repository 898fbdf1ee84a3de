"""Table I: Joint training per loss, per object, with the experts' row; see
cpd.results.tables.loss_table."""

from cpd.distill.scores import read_score_runs
from cpd.experts.scores import read_expert_scores
from cpd.results.html import write_html
from cpd.results.tables import loss_table, loss_table_long, write_csv, write_markdown
from cpd.store.provenance import log_to, write_table_provenance

log_to(snakemake.log[0])
stream = snakemake.params.stream
runs = read_score_runs(
    {loss: snakemake.input[loss] for loss in snakemake.params.losses}, stream, joint=True
)
joint_scores = {loss: [matrix[0] for matrix in matrices] for loss, matrices in runs.items()}
experts = read_expert_scores(stream, snakemake.input.experts)
output = snakemake.output
title = f"Table I: losses (scale: {snakemake.params.scale})"
table = loss_table(joint_scores, experts, stream)
write_csv(table, output.table)
write_markdown(table, output.markdown, title=title)
write_csv(loss_table_long(joint_scores, stream), output.long)
write_table_provenance(
    output.provenance,
    "table_loss",
    {
        "losses": snakemake.params.losses,
        "stream": snakemake.params.stream,
        "scale": snakemake.params.scale,
    },
    snakemake.params.code,
    [path for path in snakemake.input if path],
)
write_html(output.markdown, output.html, title)
