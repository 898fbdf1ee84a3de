"""One figure of the results, chosen by the rule's ``figure`` param; see cpd.results.figures."""

import json
from pathlib import Path

from cpd.distill.scores import read_stream_scores
from cpd.results.figures import plot_avg_vs_memory, plot_learning_curves, plot_score_matrix
from cpd.results.tables import avg_row
from cpd.store.provenance import log_to

log_to(snakemake.log[0])
params = snakemake.params
output = snakemake.output[0]


def score_matrix() -> None:
    runs = [read_stream_scores(path, params.stream) for path in snakemake.input.scores]
    plot_score_matrix(output, runs, params.stream, params.title, limit=params.score_limit)


def avg_vs_memory() -> None:
    avg_by_memory, references = {}, {}
    for strategy in params.strategies:
        avgs = [avg_row(read_stream_scores(p, params.stream)) for p in snakemake.input[strategy]]
        if strategy in params.replay:
            # Inputs are M-major, then run (avg_vs_memory_inputs in common.smk).
            avg_by_memory[strategy] = {
                m: avgs[k * params.runs : (k + 1) * params.runs]
                for k, m in enumerate(params.memory_sizes)
            }
        else:
            references[strategy] = avgs
    plot_avg_vs_memory(output, avg_by_memory, references)


def learning_curves() -> None:
    name = snakemake.wildcards.object
    curves = {
        f"{name} seed {seed}": path
        for seed, path in zip(params.seeds, snakemake.input.curves, strict=True)
    }
    chosen = json.loads(Path(snakemake.input.selection).read_text())["seed"]
    title = f"Expert learning curves: {name}"
    plot_learning_curves(output, curves, title, selected=f"{name} seed {chosen}")


FIGURES = {
    "score_matrix": score_matrix,
    "avg_vs_memory": avg_vs_memory,
    "learning_curves": learning_curves,
}
if params.figure not in FIGURES:
    raise ValueError(f"unknown figure {params.figure!r}; known: {sorted(FIGURES)}")
FIGURES[params.figure]()
