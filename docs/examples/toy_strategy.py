"""A strategy of one's own, outside the package: the example of docs/extending.md.

ToyNaive fine-tunes on each new experience only, as Naive does, so its tables equal
Naive's run for run (same seeds): what the guide's test checks. A real strategy overrides
``_prepare`` (what to train on), ``_commit`` (what to keep) and, to keep parameters
rather than data, ``observe`` (see cpd.distill.lwf).
"""

from cpd.distill.strategies import Naive, register_strategy


@register_strategy
class ToyNaive(Naive):
    """Naive under another name, kept apart from the paper's strategies."""

    name = "ToyNaive"
    baseline = False  # not a bound of the paper's Table II
    in_paper = False  # never in the paper's comparison or findings
