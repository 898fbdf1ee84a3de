"""Every cell we produce beside the paper's, and the paper's findings checked;
see cpd.results.paper and cpd.results.findings."""

from cpd.experts.scores import read_expert_scores
from cpd.results.findings import check_findings, findings_markdown
from cpd.results.html import write_html
from cpd.results.paper import compare, comparison_markdown, load_paper, our_cells
from cpd.results.tables import write_csv
from cpd.store.provenance import atomic_path, log_to

log_to(snakemake.log[0])
stream = snakemake.params.stream
ours = our_cells(
    {m: snakemake.input[f"cpd_M{m}"] for m in snakemake.params.memory_sizes},
    snakemake.input.loss,
    snakemake.input.baselines,
    {
        "Expert": read_expert_scores(stream, snakemake.input.experts),
        "Expert, reference physics": read_expert_scores(
            stream, snakemake.input.experts, "score_reference"
        ),
    },
)
comparison = compare(load_paper(), ours)
write_csv(comparison, snakemake.output.table)
with atomic_path(snakemake.output.markdown) as tmp:
    tmp.write_text(comparison_markdown(comparison), encoding="utf-8")
note = (
    f"Stream {', '.join(stream)}; memory sizes {snakemake.params.memory_sizes}. "
    "Ours: mean over runs with a 95% bootstrap interval. Table I is built from Joint "
    "training (one experience with every demonstration), see docs/design.md. Experts are scored "
    "at the config's physics and at the reference physics (substep 0.0004 s, 50 solver "
    "iterations, settling reset): the paper's experts are at the latter."
)
with atomic_path(snakemake.output.findings) as tmp:
    tmp.write_text(findings_markdown(check_findings(comparison, stream), note), encoding="utf-8")
write_html(snakemake.output.markdown, snakemake.output.html, "Against the paper")
write_html(snakemake.output.findings, snakemake.output.findings_html, "Findings")
