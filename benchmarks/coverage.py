"""Coverage of the 95% t-interval and the verdicts' false rates on synthetic scores with a
known truth (cpd.results.coverage), for docs/design.md's table:

    .venv/bin/python benchmarks/coverage.py
"""

from __future__ import annotations

from cpd.results import coverage


def main() -> None:
    print("| noise | runs | cell | difference | false reproduced | false not reproduced |")
    print("|---|---:|---:|---:|---:|---:|")
    for name, noise in coverage.STRUCTURES.items():
        for runs in (3, 5, 10):
            cell, difference = coverage.coverage(noise, runs)
            false_for, _ = coverage.boundary_rates(noise, runs, clear=3)
            _, false_against = coverage.boundary_rates(noise, runs)
            print(
                f"| {name} | {runs} | {cell:.1%} | {difference:.1%} | {false_for:.1%} "
                f"| {false_against:.1%} |"
            )


if __name__ == "__main__":
    main()
