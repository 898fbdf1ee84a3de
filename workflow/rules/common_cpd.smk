# Shared by the continual stage, its tables and figures (distill.smk, results.smk):
# run directories, table paths and their input functions.

from cpd.dag import made_from_rules
from cpd.distill.plugins import strategy_file_hash
from cpd.distill.settings import (
    BASELINE_STRATEGIES,
    FIRST_SHARED_STRATEGIES,
    FIRST_STRATEGY,
    STREAM_WITHOUT_M,
    REPLAY_STRATEGIES,
    relevant_distill_settings,
)
from cpd.plan import shipped_minutes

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

# The first experience, the same for every strategy that trains on it alone
# (FIRST_SHARED_STRATEGIES: every M, Naive, Cumulative), computed once per loss and run
# (rule distill_first; cpd.distill.run.run_first_experience).
FIRST_DIR = result("cpd/first/{loss}/run{run}")
FIRST = {
    "first_record": f"{FIRST_DIR}/first.json",
    "first_student": students_after(FIRST_DIR, CONFIG.objects[:1])[0],
}


def shared_first(wildcards):
    """The shared first experience a run starts from, for the strategies that share it."""
    if wildcards.strategy not in FIRST_SHARED_STRATEGIES:
        return {}
    return {name: path.format(**wildcards) for name, path in FIRST.items()}


def student_policy(strategy, memory_size):
    """The recorded policy name of a strategy's final student (run 0, the tables' loss)."""
    return f"student-{strategy}" if memory_size is None else f"student-{strategy}-M{memory_size}"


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


def run_dir(strategy, memory_size, loss, run):
    """The directory of one continual run: the one place that knows which runs depend
    on M (replay strategies, under M{M}) and which do not (Joint, STREAM_WITHOUT_M)."""
    if strategy == "Joint":
        return CPD_RUN_DIR["joint"].format(loss=loss, run=run)
    if strategy in STREAM_WITHOUT_M:
        return CPD_RUN_DIR["baseline"].format(strategy=strategy, loss=loss, run=run)
    return CPD_RUN_DIR["replay"].format(strategy=strategy, M=memory_size, loss=loss, run=run)


def memory_sizes_of(strategy):
    """The memory sizes a strategy runs at: each configured M for a replay strategy,
    [None] (one run, no M) for every other."""
    return list(CONFIG.memory_sizes) if strategy in REPLAY_STRATEGIES else [None]


def cpd_scores(strategy, memory_size, loss, run, kind="scores"):
    """scores.csv (or another file ``kind`` of cpd_run_files) of one run."""
    return cpd_run_files(run_dir(strategy, memory_size, loss, run))[kind]


# The final student of each configured strategy can be recorded like an expert.
POLICY_MODELS.update(
    {
        student_policy(strategy, m): cpd_scores(strategy, m, CONFIG.distill.loss, 0, "student")
        for strategy in CONFIG.strategies
        for m in memory_sizes_of(strategy)
    }
)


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
        strategy: [p for m in memory_sizes_of(strategy) for p in score_runs(strategy, m)]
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
    shares_first = any(s in FIRST_SHARED_STRATEGIES for s in [*replay, *without_m])
    return [
        *(expand(list(FIRST.values()), loss=loss, run=runs) if shares_first else []),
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
        for m in memory_sizes_of(strategy):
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
    every machine; settings of a scale without figures are left out. A setting that shares
    its first experience is charged that job too (an upper bound where two share one)."""
    shipped = shipped_minutes(SCALE)
    first = shipped["distill_first"][0] if "distill_first" in shipped else 0.0
    return {
        name: shipped[distill_rule(name)][0]
        + (first if name.split("_M")[0] in FIRST_SHARED_STRATEGIES else 0.0)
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
        for m in memory_sizes_of(strategy):
            label = strategy if m is None else f"{strategy}-M{m}"
            policies[label] = [
                cpd_scores(strategy, m, CONFIG.distill.loss, run, "student")
                for run in range(CONFIG.runs)
            ]
    return policies


def unseen_inputs():
    """The model files of unseen_policy_models, one named input per policy."""
    return {label.replace("-", "_"): paths for label, paths in unseen_policy_models().items()}


def made_from():
    """Results and the results they are made from (read from the rules, cpd.dag),
    producers before consumers.

    Checked by set_aside_stale before Snakemake plans: an output whose inputs
    have gone is moved aside, so it is rebuilt instead of reported up to date
    (inputs as its provenance records them where this config's are not all
    there: cpd.store.lineage.made_from_as_recorded).
    """
    loss = CONFIG.distill.loss
    checked = [
        *expand(EXPERT["best_model"], object=GAIT_OBJECTS, seed=CONFIG.expert_seeds),
        *expand(DEMOS, object=CONFIG.objects),
        *expand(EXPERT_SCORES["scores"], object=CONFIG.objects),
        *(
            path
            for strategy in CONFIG.strategies
            for m in memory_sizes_of(strategy)
            for path in score_runs(strategy, m, loss)
        ),
        *(path for run_loss in CONFIG.losses for path in score_runs("Joint", loss=run_loss)),
        *expand(CPD_TABLE["table"], M=CONFIG.memory_sizes),
        LOSS_TABLE["table"],
        BASELINES_TABLE["table"],
        PAPER_COMPARISON["table"],
        *([UNSEEN_TABLE["table"]] if CONFIG.unseen_objects else []),
    ]
    return made_from_rules(workflow, checked)
