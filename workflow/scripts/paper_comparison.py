"""Every cell we produce beside the paper's, and the paper's findings checked;
see cpd.results.paper and cpd.results.findings."""

from cpd.distill.scores import read_episode_scores
from cpd.experts.scores import read_expert_scores
from cpd.results.figures import plot_ours_vs_paper
from cpd.results.findings import Evidence, check_findings, score_matrices
from cpd.results.findings_report import findings_markdown
from cpd.results.html import write_html
from cpd.results.paper import compare, comparison_markdown, load_paper, memory_note, our_cells
from cpd.results.tables import write_csv
from cpd.store.provenance import atomic_path, log_to

log_to(snakemake.log[0])
params = snakemake.params
stream = params.stream
experts = read_expert_scores(stream, snakemake.input.experts)
ours = our_cells(
    {m: snakemake.input[f"cpd_M{m}"] for m in params.memory_sizes},
    snakemake.input.loss,
    snakemake.input.baselines,
    {
        "Expert": experts,
        "Expert, reference physics": read_expert_scores(
            stream, snakemake.input.experts, "score_reference"
        ),
        "Expert in hand, reference physics": read_expert_scores(
            stream, snakemake.input.experts, "in_hand_score_reference"
        ),
    },
)
comparison = compare(load_paper(), ours)
n_runs = f"{params.runs} run{'s' if params.runs != 1 else ''}"
n_episodes = f"{params.episodes} episode{'s' if params.episodes != 1 else ''}"
scale = f" (scale: {params.scale}, {n_runs} x {n_episodes})"
memory = memory_note(params.memory_sizes, params.demo_episodes)
write_csv(comparison, snakemake.output.table)
with atomic_path(snakemake.output.markdown) as tmp:
    tmp.write_text(comparison_markdown(comparison, scale, memory), encoding="utf-8")

episodes = {
    name: [read_episode_scores(path, stream) for path in snakemake.input[f"episodes_{name}"]]
    for name in params.settings
}
evidence = Evidence(
    score_matrices(episodes),
    stream=tuple(stream),
    memory_sizes=tuple(params.memory_sizes),
    smoke=params.scale == "smoke",
    run_minutes=params.run_minutes,
)
note = (
    f"Stream {', '.join(stream)}. {memory} Ours: mean over {n_runs}, each scored on the same "
    f"evaluation starts ({n_episodes} per object); every interval is the 95% t-interval over runs "
    "(R - 1 degrees of freedom) of a run-level value, and settings are paired by run (runs "
    "share their seeds). Verdicts: reproduced when every component's interval lies above 0; "
    "not reproduced when one lies below 0 after Holm's correction over the finding's "
    'components; inconclusive otherwise (docs/design.md, "Intervals and verdicts"). '
    "Table I is built from Joint training (one experience with every demonstration)."
)
text = findings_markdown(check_findings(evidence), evidence, scale, note)
with atomic_path(snakemake.output.findings) as tmp:
    tmp.write_text(text, encoding="utf-8")
write_html(snakemake.output.markdown, snakemake.output.html, f"Against the paper{scale}")
write_html(snakemake.output.findings, snakemake.output.findings_html, f"Findings{scale}")
plot_ours_vs_paper(comparison, snakemake.output.figure, f"Ours against the paper{scale}")
