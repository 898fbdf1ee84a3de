# Shared by every stage: the typed config, per-stage code hashes, the paths of
# every artifact (built here and in common_cpd.smk only), and the experts' input
# functions.

import sys
from pathlib import Path

from cpd.config import Config, expert_recipe, misplaced_target, recipe_label, scale_name
from cpd.store.codehash import rule_code
from cpd.store.provenance import canonical, set_aside_stale, stale_outputs


# Cross-field checks the schema cannot express (e.g. PPO budgets in whole
# rollouts) fail here, before any job runs.
CONFIG = Config.from_dict(config)


# Which scale the config makes (smoke, default, paper; named by its results_dir): pages
# and tables say it.
SCALE = scale_name(config["results_dir"])

# Each scale writes its own tree (results_dir, logs_dir), so running one scale
# never replaces another's results.
RESULTS = config["results_dir"]
LOGS = config["logs_dir"]


# A target under another scale's results tree gets the config that makes it, not
# Snakemake's "no rule to produce". The command line, since Snakemake parses this
# file before it sets its targets.
if workflow.is_main_process and (
    problem := misplaced_target(
        sys.argv[1:], RESULTS, ["config.yaml", *map(str, workflow.overwrite_configfiles)]
    )
):
    sys.exit(f"cpd: {problem}")


def result(path):
    """The path of a result inside this config's results directory."""
    return f"{RESULTS}/{path}"


wildcard_constraints:
    object=r"[a-z][a-z0-9]*",
    seed=r"\d+",
    policy=r"[A-Za-z0-9-]+",
    M=r"\d+",
    loss=r"[A-Za-z0-9_]+",  # any loss name of the registry (cpd.distill.losses)
    run=r"\d+",


WORKFLOW_DIR = Path(workflow.basedir) / "workflow"


def code_of(rule_name):
    """The hash of what a rule executes (its text, script and the cpd modules the script
    imports; see cpd.store.codehash). A rule param, so editing any of them reruns exactly the
    rules that run it, and their descendants through the files they make."""
    return rule_code(rule_name, WORKFLOW_DIR)


# The config sections, key order normalised so that reordering a YAML file
# reruns nothing (Snakemake compares params by repr).
SECTION = {
    name: canonical(config[name])
    for name in ("gait", "physics", "ppo", "demos", "record", "distill", "eval", "selection")
}


EXPERT = {
    name: result(f"experts/{{object}}/seed{{seed}}/{name}{suffix}")
    for name, suffix in (
        ("best_model", ".zip"),
        ("final_model", ".zip"),
        ("evaluations", ".csv"),
        ("meta", ".json"),
        ("timing", ".json"),
        ("top_models", ".zip"),
    )
}
EXPERT_CHECKPOINTS = result("experts/{object}/seed{seed}.ckpt")
# The gait primitive of expert_method gait_residual, one per expert (object, seed).
GAIT = {
    "gait": result("experts/{object}/seed{seed}/gait.json"),
    "generations": result("experts/{object}/seed{seed}/gait_generations.csv"),
}
SELECTED = {
    "selection": result("experts/{object}/selected.json"),
    "model": result("experts/{object}/selected_model.zip"),
}
DEMOS = result("demos/{object}.h5")
RECORDING = result("recordings/{policy}_{object}.rrd")
MANIFEST = result("manifest.json")

# Which model file each recorded policy name stands for.
POLICY_MODELS = {"expert": SELECTED["model"]}


def log_path(rule_name, pattern):
    return f"{LOGS}/{rule_name}/{pattern}.log"


def benchmark_path(rule_name, pattern):
    return f"{LOGS}/benchmarks/{rule_name}/{pattern}.tsv"


# Each object's expert recipe: the config with its expert_overrides merged (the
# config's own sections, unchanged, for an object without overrides).
RECIPES = {name: expert_recipe(config, name) for name in CONFIG.objects}


def recipe_section(name):
    """An expert job's ``name`` section (gait, ppo, physics), from its object's recipe."""
    return lambda wildcards: canonical(RECIPES[wildcards.object][name])


def recipe_method(wildcards):
    return RECIPES[wildcards.object]["expert_method"]


GAIT_OBJECTS = [
    name for name in CONFIG.objects if RECIPES[name]["expert_method"] == "gait_residual"
]


def expert_gait(wildcards):
    """The gait a residual expert trains over; nothing for plain PPO experts."""
    if recipe_method(wildcards) != "gait_residual":
        return {}
    return {"gait": GAIT["gait"].format(**wildcards)}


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
        *expand(list(GAIT.values()), object=GAIT_OBJECTS, seed=CONFIG.expert_seeds),
        *expand(list(SELECTED.values()), object=CONFIG.objects),
        *expand(DEMOS, object=CONFIG.objects),
        *expand(RECORDING, policy="expert", object=CONFIG.objects),
    ]


# The selected expert's evaluation episodes (evaluate_expert).
EXPERT_SCORES = {
    "scores": result("experts/{object}/scores.csv"),
    "meta": result("experts/{object}/scores.json"),
}
