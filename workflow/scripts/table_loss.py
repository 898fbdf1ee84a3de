"""Table I: Joint training per loss, per object, with the experts' row; see
cpd.tables.loss_table."""

from cpd.continual import read_expert_score, read_stream_scores
from cpd.provenance import log_to
from cpd.tables import loss_table, loss_table_long, write_csv, write_markdown

log_to(snakemake.log[0])
stream = snakemake.params.stream
joint_scores = {
    loss: [read_stream_scores(path, stream, joint=True)[0] for path in snakemake.input[loss]]
    for loss in snakemake.params.losses
}
experts = {
    name: read_expert_score(path)
    for name, path in zip(stream, snakemake.input.experts, strict=True)
}
output = snakemake.output
table = loss_table(joint_scores, experts, stream)
write_csv(table, output.table)
write_markdown(table, output.markdown)
write_csv(loss_table_long(joint_scores, stream), output.long)
