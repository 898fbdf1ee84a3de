# The guide's strategy of one's own (docs/extending.md) beside Naive, at the smoke
# scale: ToyNaive is Naive under another name, so its column equals Naive's.
#   .venv/bin/snakemake -j2 results-smoke/tables/cpd_M100.csv --configfile workflow/configs/smoke.yaml workflow/configs/toy_strategy.yaml
strategy_modules: [docs/examples/toy_strategy.py]
strategies: [Naive, ToyNaive]
