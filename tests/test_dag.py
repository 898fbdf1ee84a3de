"""cpd.dag: what each result is made from, asked of a real Snakemake's rules."""

from __future__ import annotations

import json
import subprocess
import textwrap
from pathlib import Path

from conftest import SNAKEMAKE

TINY = textwrap.dedent(
    """
    import json
    from cpd.dag import AmbiguousProducer, made_from_rules

    def runs(wildcards):
        return [f"results/run{r}/scores.csv" for r in range(int(wildcards.n))]

    rule all:
        input: "results/table3.csv"

    rule run:
        input: "source.txt"
        output: "results/run{r}/scores.csv"
        shell: "touch {output}"

    rule table:
        input: runs, "source.txt"
        output: "results/table{n}.csv"
        wildcard_constraints: n=r"\\d+"
        shell: "touch {output}"

    rule twin:
        output: "results/twin.txt"
        shell: "touch {output}"

    rule twin_again:
        output: "results/{name}.txt"
        shell: "touch {output}"

    made = made_from_rules(
        workflow, ["results/table2.csv", "results/run0/scores.csv", "elsewhere.txt"]
    )
    try:
        made_from_rules(workflow, ["results/twin.txt"])
        ambiguous = ""
    except AmbiguousProducer as error:
        ambiguous = str(error)
    json.dump({"chain": made, "ambiguous": ambiguous}, open("chain.json", "w"))
    """
)


def test_inputs_come_from_the_rules_and_only_results_count(tmp_path: Path) -> None:
    (tmp_path / "Snakefile").write_text(TINY)
    (tmp_path / "source.txt").write_text("")
    result = subprocess.run(
        [*SNAKEMAKE, "-n", "--quiet"], cwd=tmp_path, capture_output=True, text=True, check=False
    )
    assert result.returncode == 0, result.stdout + result.stderr
    found = json.loads((tmp_path / "chain.json").read_text())
    # The input function's runs, in its order; the source file and the output no rule
    # produces are left out.
    assert found["chain"] == {
        "results/table2.csv": ["results/run0/scores.csv", "results/run1/scores.csv"],
        "results/run0/scores.csv": [],
    }
    assert found["ambiguous"] == (
        "results/twin.txt is produced by several rules (twin, twin_again)"
    )
