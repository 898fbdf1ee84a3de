"""What each result is made from, read from the workflow's own rules.

The stale check (``cpd.store.provenance.set_aside_stale``) needs, before
Snakemake plans, each result and the results it is made from. Rather than a
second description of the DAG beside the rules' input functions, this asks the
rules: the one that produces the output, its wildcards, its inputs expanded
as Snakemake would expand them, and of those the ones a rule produces (results,
not source files). Snakemake's ``Rule`` API (``is_producer``, ``get_wildcards``,
``expand_input``) is what its own DAG builder calls.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any


class AmbiguousProducer(ValueError):
    """Two rules produce one output: the chain would not know which inputs it has."""


def producer(rules: Sequence[Any], output: str) -> Any | None:
    """The rule that produces ``output``, None when no rule does."""
    found = [rule for rule in rules if rule.is_producer(output)]
    if len(found) > 1:
        names = ", ".join(rule.name for rule in found)
        raise AmbiguousProducer(f"{output} is produced by several rules ({names})")
    return found[0] if found else None


def made_from_rules(workflow: Any, outputs: Iterable[str]) -> dict[str, list[str]]:
    """``output -> the produced inputs its rule reads``, in the order of ``outputs``.

    Outputs no rule produces are left out. Inputs are kept only where a rule
    produces them, so the chain holds results only (a strategy's own file, a
    mesh or the config are not results that could go stale).
    """
    rules = [rule for rule in workflow.rules if rule.output]
    produced: dict[str, bool] = {}  # a table's runs are the inputs of several outputs

    def is_result(path: str) -> bool:
        if path not in produced:
            produced[path] = producer(rules, path) is not None
        return produced[path]

    chain: dict[str, list[str]] = {}
    for output in outputs:
        rule = producer(rules, output)
        if rule is None:
            continue
        inputs = rule.expand_input(rule.get_wildcards(output))[0]
        chain[output] = [path for path in dict.fromkeys(map(str, inputs)) if is_result(path)]
    return chain
