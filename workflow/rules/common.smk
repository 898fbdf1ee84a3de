# Shared by every stage: the typed config, per-stage code hashes, the paths of
# every artifact (built here only), and input functions.

from cpd.config import Config
from cpd.provenance import canonical, code_hash


# Cross-field checks the schema cannot express (e.g. PPO budgets in whole
# rollouts) fail here, before any job runs.
CONFIG = Config.from_dict(config)


wildcard_constraints:
    object=r"[a-z][a-z0-9]*",
    seed=r"\d+",
    policy=r"[A-Za-z0-9-]+",


# The cpd modules (relative to cpd/) that each stage executes. Their hash is a
# param of the stage's rules, so editing a module reruns exactly the stages that
# run it, and their descendants through the files they make.
STAGE_MODULES = {
    "experts": ["sim", "experts.py", "evaluate.py"],
    "select": ["experts.py"],
    "demos": ["sim", "experts.py", "evaluate.py", "demos.py"],
    "record": ["sim", "record.py"],
    "manifest": ["provenance.py"],
}
CODE = {stage: code_hash(modules) for stage, modules in STAGE_MODULES.items()}

# The config sections, key order normalised so that reordering a YAML file
# reruns nothing (Snakemake compares params by repr).
SECTION = {name: canonical(config[name]) for name in ("physics", "ppo", "demos", "record")}


EXPERT = {
    name: f"results/experts/{{object}}/seed{{seed}}/{name}{suffix}"
    for name, suffix in (
        ("best_model", ".zip"),
        ("final_model", ".zip"),
        ("evaluations", ".csv"),
        ("meta", ".json"),
    )
}
EXPERT_CHECKPOINTS = "results/experts/{object}/seed{seed}.ckpt"
SELECTED = {
    "selection": "results/experts/{object}/selected.json",
    "model": "results/experts/{object}/selected_model.zip",
}
DEMOS = "results/demos/{object}.h5"
RECORDING = "results/recordings/{policy}_{object}.rrd"
MANIFEST = "results/manifest.json"

# Which model file each recorded policy name stands for.
POLICY_MODELS = {"expert": SELECTED["model"]}


def log_path(rule_name, pattern):
    return f"logs/{rule_name}/{pattern}.log"


def benchmark_path(rule_name, pattern):
    return f"logs/benchmarks/{rule_name}/{pattern}.tsv"


def candidates(kind):
    """One object's ``kind`` file (see EXPERT) of every expert seed."""
    return expand(EXPERT[kind], seed=CONFIG.expert_seeds, allow_missing=True)


def policy_model(wildcards):
    """The model file behind a recording's ``policy`` wildcard."""
    if wildcards.policy not in POLICY_MODELS:
        raise ValueError(
            f"unknown policy {wildcards.policy!r} in a recording; known: {sorted(POLICY_MODELS)}"
        )
    return POLICY_MODELS[wildcards.policy].format(object=wildcards.object)


def part1_results():
    """Every result of experts, demonstrations and expert recordings."""
    return [
        *expand(list(EXPERT.values()), object=CONFIG.objects, seed=CONFIG.expert_seeds),
        *expand(list(SELECTED.values()), object=CONFIG.objects),
        *expand(DEMOS, object=CONFIG.objects),
        *expand(RECORDING, policy="expert", object=CONFIG.objects),
    ]
