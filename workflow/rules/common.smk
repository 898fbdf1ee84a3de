# Shared by every stage: the typed config, per-stage code hashes, the paths of
# every artifact (built here only), and input functions.

import sys
from pathlib import Path
from types import SimpleNamespace

from cpd.config import Config, expert_recipe, misplaced_target, recipe_label, scale_name
from cpd.distill.plugins import strategy_file_hash
from cpd.distill.settings import (
    BASELINE_STRATEGIES,
    STREAM_WITHOUT_M,
    REPLAY_STRATEGIES,
    relevant_distill_settings,
)
from cpd.plan import shipped_minutes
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


# ---- Continual distillation, tables and figures (distill.smk, results.smk) ----

# Naive, Cumulative and the strategies that keep no episodes (STREAM_WITHOUT_M) do
# not depend on M, so their runs live at paths without it and are computed once
# whatever memory sizes the tables ask for; Joint likewise.
CPD_RUN_DIR = {
    "replay": result("cpd/{strategy}/M{M}/{loss}/run{run}"),
    "baseline": result("cpd/{strategy}/{loss}/run{run}"),
    "joint": result("cpd/Joint/{loss}/run{run}"),
}


def cpd_run_files(run_dir):
    """The fixed outputs of one continual run (see cpd.distill.run.RunFiles)."""
    return {
        "student": f"{run_dir}/student.zip",
        "scores": f"{run_dir}/scores.csv",
        "episodes": f"{run_dir}/episodes.csv",
        "train_log": f"{run_dir}/train_log.csv",
        "meta": f"{run_dir}/meta.json",
        "timing": f"{run_dir}/timing.json",
    }


def students_after(run_dir, experiences):
    """The student saved after each experience (cpd.distill.run.student_after_name)."""
    return [f"{run_dir}/student_after_{i}_{name}.zip" for i, name in enumerate(experiences)]


CPD_RUN = {kind: cpd_run_files(run_dir) for kind, run_dir in CPD_RUN_DIR.items()}
# The final student of each configured strategy (run 0, the tables' loss) can be
# recorded like an expert: policy "student-{strategy}" or "student-{strategy}-M{M}".
POLICY_MODELS.update(
    {
        f"student-{strategy}-M{M}": CPD_RUN["replay"]["student"].format(
            strategy=strategy, M=M, loss=CONFIG.distill.loss, run=0
        )
        for strategy in CONFIG.strategies
        if strategy in REPLAY_STRATEGIES
        for M in CONFIG.memory_sizes
    }
    | {
        f"student-{strategy}": CPD_RUN["baseline"]["student"].format(
            strategy=strategy, loss=CONFIG.distill.loss, run=0
        )
        for strategy in CONFIG.strategies
        if strategy in STREAM_WITHOUT_M
    }
)
EXPERT_SCORES = {
    "scores": result("experts/{object}/scores.csv"),
    "meta": result("experts/{object}/scores.json"),
}
CPD_TABLE = {
    "table": result("tables/cpd_M{M}.csv"),
    "markdown": result("tables/cpd_M{M}.md"),
    "long": result("tables/cpd_M{M}_long.csv"),
    "metrics": result("tables/metrics_M{M}.csv"),
    "metrics_markdown": result("tables/metrics_M{M}.md"),
    "html": result("tables/cpd_M{M}.html"),
    "metrics_html": result("tables/metrics_M{M}.html"),
    "provenance": result("tables/cpd_M{M}.json"),
}
LOSS_TABLE = {
    "table": result("tables/loss.csv"),
    "markdown": result("tables/loss.md"),
    "long": result("tables/loss_long.csv"),
    "html": result("tables/loss.html"),
    "provenance": result("tables/loss.json"),
}
EXPERTS_TABLE = {
    "table": result("tables/experts.csv"),
    "markdown": result("tables/experts.md"),
    "html": result("tables/experts.html"),
    "provenance": result("tables/experts.json"),
}
BASELINES_TABLE = {
    "table": result("tables/baselines.csv"),
    "markdown": result("tables/baselines.md"),
    "long": result("tables/baselines_long.csv"),
    "html": result("tables/baselines.html"),
    "provenance": result("tables/baselines.json"),
}
PAPER_COMPARISON = {
    "table": result("tables/paper_comparison.csv"),
    "markdown": result("tables/paper_comparison.md"),
    "html": result("tables/paper_comparison.html"),
    "findings": result("findings.md"),
    "findings_html": result("findings.html"),
    "figure": result("figures/ours_vs_paper.png"),
}
UNSEEN_TABLE = {
    "table": result("tables/unseen.csv"),
    "markdown": result("tables/unseen.md"),
    "html": result("tables/unseen.html"),
}
FIGURE = {
    "scores_replay": result("figures/scores_{strategy}_M{M}.png"),
    "scores_baseline": result("figures/scores_{strategy}.png"),
    "avg_vs_memory": result("figures/avg_vs_memory.png"),
    "learning_curves": result("figures/learning_curves_{object}.png"),
}


def cpd_scores(strategy, memory_size, loss, run, kind="scores"):
    """scores.csv (or another file ``kind`` of cpd_run_files) of one run: the one place
    that knows which strategies depend on M."""
    if strategy == "Joint":
        return CPD_RUN["joint"][kind].format(loss=loss, run=run)
    if strategy in STREAM_WITHOUT_M:
        return CPD_RUN["baseline"][kind].format(strategy=strategy, loss=loss, run=run)
    return CPD_RUN["replay"][kind].format(strategy=strategy, M=memory_size, loss=loss, run=run)


def score_runs(strategy, memory_size=None, loss=None, kind="scores"):
    """scores.csv of every run of a setting; the continual strategies' loss by default."""
    loss = CONFIG.distill.loss if loss is None else loss
    return [cpd_scores(strategy, memory_size, loss, run, kind) for run in range(CONFIG.runs)]


def expert_scores():
    return expand(EXPERT_SCORES["scores"], object=CONFIG.objects)


def experts_table_inputs():
    """Per object (stream order): selection, scores, and every seed's meta.json."""
    return {
        "selections": expand(SELECTED["selection"], object=CONFIG.objects),
        "scores": expert_scores(),
        "metas": expand(EXPERT["meta"], object=CONFIG.objects, seed=CONFIG.expert_seeds),
        "timings": expand(EXPERT["timing"], object=CONFIG.objects, seed=CONFIG.expert_seeds),
    }


def strategy_file(wildcards):
    """The sha256 of a strategy's own file outside the package ("" for the package's)."""
    return strategy_file_hash(wildcards.strategy)


def distill_params(wildcards):
    """The distill settings a run of this strategy depends on (so that, e.g., changing
    the priority key reruns ReplayRP and ReplayRPR only)."""
    return relevant_distill_settings(wildcards.strategy, SECTION["distill"])


def cpd_table_inputs(wildcards):
    """Per configured strategy, every run's scores at memory size M; and the experts'."""
    return {
        **{strategy: score_runs(strategy, wildcards.M) for strategy in CONFIG.strategies},
        "experts": expert_scores(),
    }


def loss_table_inputs():
    """Every Joint run's scores per compared loss; and the experts'."""
    return {
        **{loss: score_runs("Joint", loss=loss) for loss in CONFIG.losses},
        "experts": expert_scores(),
    }


def baselines_table_inputs():
    """Every run's scores of Naive and Cumulative (Table II); and the experts'."""
    return {
        **{strategy: score_runs(strategy) for strategy in BASELINE_STRATEGIES},
        "experts": expert_scores(),
    }


def figure_score_runs(wildcards):
    """Every run's scores of the figure's strategy (at its M, for replay strategies)."""
    return score_runs(wildcards.strategy, wildcards.get("M"))


def avg_vs_memory_inputs():
    """Per configured strategy, every run's scores: replay strategies for each memory
    size (M-major, then run), Naive and Cumulative once (the M-independent references)."""
    return {
        strategy: (
            [p for m in CONFIG.memory_sizes for p in score_runs(strategy, m)]
            if strategy in REPLAY_STRATEGIES
            else score_runs(strategy)
        )
        for strategy in CONFIG.strategies
    }


def cpd_results():
    """Every table and figure of the continual-distillation stage."""
    replay = [s for s in CONFIG.strategies if s in REPLAY_STRATEGIES]
    without_m = [s for s in CONFIG.strategies if s in STREAM_WITHOUT_M]
    return [
        *expand(list(CPD_TABLE.values()), M=CONFIG.memory_sizes),
        *LOSS_TABLE.values(),
        *BASELINES_TABLE.values(),
        *EXPERTS_TABLE.values(),
        *PAPER_COMPARISON.values(),
        *(UNSEEN_TABLE.values() if CONFIG.unseen_objects else []),
        *expand(FIGURE["scores_replay"], strategy=replay, M=CONFIG.memory_sizes),
        *expand(FIGURE["scores_baseline"], strategy=without_m),
        *([FIGURE["avg_vs_memory"]] if replay else []),
        *expand(FIGURE["learning_curves"], object=CONFIG.objects),
    ]


def student_recordings():
    """A recording of every final student on every object of the stream."""
    students = [name for name in POLICY_MODELS if name.startswith("student-")]
    return expand(RECORDING, policy=students, object=CONFIG.objects)


def cpd_run_outputs():
    """Every file of every run the tables use, and the experts' scores (for the manifest)."""
    replay = [s for s in CONFIG.strategies if s in REPLAY_STRATEGIES]
    # Table II's bounds always, and the configured strategies that keep no episodes.
    without_m = [s for s in dict.fromkeys([*BASELINE_STRATEGIES, *CONFIG.strategies]) if s in STREAM_WITHOUT_M]
    runs = range(CONFIG.runs)
    loss = CONFIG.distill.loss
    replay_files = [*CPD_RUN["replay"].values(), *students_after(CPD_RUN_DIR["replay"], CONFIG.objects)]
    baseline_files = [*CPD_RUN["baseline"].values(), *students_after(CPD_RUN_DIR["baseline"], CONFIG.objects)]
    joint_files = [*CPD_RUN["joint"].values(), *students_after(CPD_RUN_DIR["joint"], ["joint"])]
    return [
        *expand(replay_files, strategy=replay, M=CONFIG.memory_sizes, loss=loss, run=runs),
        *expand(baseline_files, strategy=without_m, loss=loss, run=runs),
        *expand(joint_files, loss=CONFIG.losses, run=runs),
        *expand(list(EXPERT_SCORES.values()), object=CONFIG.objects),
    ]


def configured(wildcards):
    """No files: refuses a target whose wildcards name values outside the config.

    Without it, results/tables/cpd_M7.csv would build although 7 is not in
    memory_sizes. Runs as an input function, so the refusal comes while the
    DAG is built, before any job, as the message alone.
    """
    allowed = {
        "object": ("objects", list(CONFIG.objects)),
        "seed": ("expert_seeds", [str(s) for s in CONFIG.expert_seeds]),
        "M": ("memory_sizes", [str(m) for m in CONFIG.memory_sizes]),
        "strategy": ("strategies", list(CONFIG.strategies)),
        "loss": ("losses or distill.loss", sorted({*CONFIG.losses, CONFIG.distill.loss})),
        "run": ("runs", [str(r) for r in range(CONFIG.runs)]),
    }
    for name, value in wildcards.items():
        if name in allowed and value not in allowed[name][1]:
            key, values = allowed[name]
            # SystemExit, not an exception: Snakemake would wrap it in a traceback.
            sys.exit(
                f"cpd: {name} {value!r} is not in the config's {key} ({', '.join(values)}); "
                f"add it to {key} or ask for a target within them"
            )
    return []


def episode_settings():
    """Every setting the findings compare, by name, with each run's episodes.csv: the
    replay strategies and Cumulative per memory size, Naive, and Joint per loss."""
    settings = {}
    for strategy in CONFIG.strategies:
        sizes = CONFIG.memory_sizes if strategy in REPLAY_STRATEGIES else [None]
        for m in sizes:
            name = strategy if m is None else f"{strategy}_M{m}"
            settings[name] = score_runs(strategy, m, kind="episodes")
    for loss in CONFIG.losses:
        settings[f"Joint_{loss}"] = score_runs("Joint", loss=loss, kind="episodes")
    return settings


def distill_rule(setting):
    """The rule that makes one run of a compared setting."""
    if setting.startswith("Joint"):
        return "distill_joint"
    return "distill_replay" if setting.split("_M")[0] in REPLAY_STRATEGIES else "distill_baseline"


def run_minutes():
    """Core-minutes of one run of each compared setting, from the shipped figures of this
    scale (cpd/data/job_minutes.csv), so the findings' price of more runs is the same on
    every machine; settings of a scale without figures are left out."""
    shipped = shipped_minutes(SCALE)
    return {
        name: shipped[distill_rule(name)][0]
        for name in episode_settings()
        if distill_rule(name) in shipped
    }


def paper_comparison_inputs():
    """Every long table (each memory size, losses, baselines), the experts' scores and
    the episodes of every compared setting (episodes_{setting})."""
    return {
        **{f"cpd_M{m}": CPD_TABLE["long"].format(M=m) for m in CONFIG.memory_sizes},
        "loss": LOSS_TABLE["long"],
        "baselines": BASELINES_TABLE["long"],
        "experts": expert_scores(),
        **{f"episodes_{name}": paths for name, paths in episode_settings().items()},
    }

# One colour scale for every score heatmap (degrees, centred on 0), so colours
# compare across strategies and memory sizes.
SCORE_LIMIT_DEG = 300


def unseen_policy_models():
    """Every selected expert and every run's final student of each configured setting."""
    policies = {f"expert-{name}": [SELECTED["model"].format(object=name)] for name in CONFIG.objects}
    for strategy in CONFIG.strategies:
        if strategy in REPLAY_STRATEGIES:
            for m in CONFIG.memory_sizes:
                policies[f"{strategy}-M{m}"] = [
                    CPD_RUN["replay"]["student"].format(
                        strategy=strategy, M=m, loss=CONFIG.distill.loss, run=run
                    )
                    for run in range(CONFIG.runs)
                ]
        else:
            policies[strategy] = [
                CPD_RUN["baseline"]["student"].format(strategy=strategy, loss=CONFIG.distill.loss, run=run)
                for run in range(CONFIG.runs)
            ]
    return policies


def unseen_inputs():
    """The model files of unseen_policy_models, one named input per policy."""
    return {label.replace("-", "_"): paths for label, paths in unseen_policy_models().items()}


def made_from():
    """Results and the inputs they were made from, producers before consumers.

    Checked by set_aside_stale before Snakemake plans: an output whose inputs
    have gone is moved aside, so it is rebuilt instead of reported up to date
    (inputs as its provenance records them where this config's are not all
    there: cpd.store.lineage.made_from_as_recorded).
    """
    loss = CONFIG.distill.loss
    chain = {}
    for name in GAIT_OBJECTS:
        for seed in CONFIG.expert_seeds:
            gait = GAIT["gait"].format(object=name, seed=seed)
            chain[EXPERT["best_model"].format(object=name, seed=seed)] = [gait]
    for name in CONFIG.objects:
        chain[DEMOS.format(object=name)] = [SELECTED["model"].format(object=name)]
        chain[EXPERT_SCORES["scores"].format(object=name)] = [SELECTED["model"].format(object=name)]
    demos = expand(DEMOS, object=CONFIG.objects)
    for strategy in CONFIG.strategies:
        for memory_size in CONFIG.memory_sizes if strategy in REPLAY_STRATEGIES else [None]:
            for path in score_runs(strategy, memory_size, loss):
                chain[path] = demos
    for run_loss in CONFIG.losses:
        for path in score_runs("Joint", loss=run_loss):
            chain[path] = demos
    for m in CONFIG.memory_sizes:
        chain[CPD_TABLE["table"].format(M=m)] = flat(cpd_table_inputs(SimpleNamespace(M=str(m))))
    chain[LOSS_TABLE["table"]] = flat(loss_table_inputs())
    chain[BASELINES_TABLE["table"]] = flat(baselines_table_inputs())
    chain[PAPER_COMPARISON["table"]] = flat(paper_comparison_inputs())
    if CONFIG.unseen_objects:
        chain[UNSEEN_TABLE["table"]] = flat(unseen_inputs())
    return chain


def flat(named_inputs):
    """The paths of an input mapping whose values are paths or lists of paths."""
    paths = []
    for value in named_inputs.values():
        paths.extend([value] if isinstance(value, str) else value)
    return paths
