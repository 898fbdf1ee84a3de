# Stage 4: results: the paper's tables, the comparison and findings, the unseen objects
# and the figures, from the score matrices of every run.
# The continual strategies use the config's distill.loss; paths and input
# functions live in common.smk.


rule table_cpd:
    input:
        configured,
        unpack(cpd_table_inputs),
    output:
        table=CPD_TABLE["table"],
        html=report(
            CPD_TABLE["html"],
            caption="../report/table_cpd.rst",
            category="Tables",
            subcategory="Replay strategies (Table III)",
            labels={"table": "cpd", "M": "{M}"},
        ),
        markdown=CPD_TABLE["markdown"],
        long=CPD_TABLE["long"],
        provenance=CPD_TABLE["provenance"],
        metrics=CPD_TABLE["metrics"],
        metrics_html=report(
            CPD_TABLE["metrics_html"],
            caption="../report/table_metrics.rst",
            category="Tables",
            subcategory="Continual-learning metrics",
            labels={"table": "metrics", "M": "{M}"},
        ),
        metrics_markdown=CPD_TABLE["metrics_markdown"],
    params:
        scale=SCALE,
        strategies=list(CONFIG.strategies),
        stream=list(CONFIG.objects),
        loss=CONFIG.distill.loss,
        code=code_of("table_cpd"),
    log:
        log_path("table_cpd", "M{M}"),
    benchmark:
        benchmark_path("table_cpd", "M{M}")
    threads: 1
    resources:
        mem_mb=1000,
    conda:
        "../envs/cpd.yaml"
    script:
        "../scripts/table_cpd.py"


rule table_loss:
    input:
        configured,
        **loss_table_inputs(),
    output:
        table=LOSS_TABLE["table"],
        html=report(
            LOSS_TABLE["html"],
            caption="../report/table_loss.rst",
            category="Tables",
            subcategory="Losses (Table I)",
            labels={"table": "loss"},
        ),
        markdown=LOSS_TABLE["markdown"],
        long=LOSS_TABLE["long"],
        provenance=LOSS_TABLE["provenance"],
    params:
        scale=SCALE,
        losses=list(CONFIG.losses),
        stream=list(CONFIG.objects),
        code=code_of("table_loss"),
    log:
        log_path("table_loss", "loss"),
    benchmark:
        benchmark_path("table_loss", "loss")
    threads: 1
    resources:
        mem_mb=1000,
    conda:
        "../envs/cpd.yaml"
    script:
        "../scripts/table_loss.py"


rule table_baselines:
    input:
        configured,
        **baselines_table_inputs(),
    output:
        table=BASELINES_TABLE["table"],
        html=report(
            BASELINES_TABLE["html"],
            caption="../report/table_baselines.rst",
            category="Tables",
            subcategory="Baselines (Table II)",
            labels={"table": "baselines"},
        ),
        markdown=BASELINES_TABLE["markdown"],
        long=BASELINES_TABLE["long"],
        provenance=BASELINES_TABLE["provenance"],
    params:
        scale=SCALE,
        strategies=BASELINE_STRATEGIES,
        stream=list(CONFIG.objects),
        loss=CONFIG.distill.loss,
        code=code_of("table_baselines"),
    log:
        log_path("table_baselines", "baselines"),
    benchmark:
        benchmark_path("table_baselines", "baselines")
    threads: 1
    resources:
        mem_mb=1000,
    conda:
        "../envs/cpd.yaml"
    script:
        "../scripts/table_baselines.py"


rule table_experts:
    input:
        configured,
        **experts_table_inputs(),
    output:
        table=EXPERTS_TABLE["table"],
        html=report(
            EXPERTS_TABLE["html"],
            caption="../report/table_experts.rst",
            category="Tables",
            subcategory="Experts",
            labels={"table": "experts"},
        ),
        markdown=EXPERTS_TABLE["markdown"],
        provenance=EXPERTS_TABLE["provenance"],
    params:
        scale=SCALE,
        stream=list(CONFIG.objects),
        seeds=list(CONFIG.expert_seeds),
        recipes={name: recipe_label(RECIPES[name]) for name in CONFIG.objects},
        code=code_of("table_experts"),
    log:
        log_path("table_experts", "experts"),
    benchmark:
        benchmark_path("table_experts", "experts")
    threads: 1
    resources:
        mem_mb=1000,
    conda:
        "../envs/cpd.yaml"
    script:
        "../scripts/table_experts.py"


rule paper_comparison:
    input:
        configured,
        **paper_comparison_inputs(),
    output:
        table=PAPER_COMPARISON["table"],
        markdown=PAPER_COMPARISON["markdown"],
        html=report(
            PAPER_COMPARISON["html"],
            caption="../report/paper_comparison.rst",
            category="Against the paper",
            subcategory="Every cell beside the paper's",
            labels={"table": "paper comparison"},
        ),
        findings=PAPER_COMPARISON["findings"],
        findings_html=report(
            PAPER_COMPARISON["findings_html"],
            caption="../report/findings.rst",
            category="Against the paper",
            subcategory="The paper's findings",
            labels={"table": "findings"},
        ),
        figure=report(
            PAPER_COMPARISON["figure"],
            caption="../report/ours_vs_paper.rst",
            category="Against the paper",
            subcategory="Every cell beside the paper's",
            labels={"figure": "ours vs paper"},
        ),
    params:
        memory_sizes=list(CONFIG.memory_sizes),
        stream=list(CONFIG.objects),
        settings=list(episode_settings()),
        run_minutes=run_minutes(),
        runs=CONFIG.runs,
        episodes=CONFIG.eval.episodes,
        demo_episodes=CONFIG.demos.episodes,
        scale=SCALE,
        code=code_of("paper_comparison"),
    log:
        log_path("paper_comparison", "paper_comparison"),
    benchmark:
        benchmark_path("paper_comparison", "paper_comparison")
    threads: 1
    resources:
        mem_mb=1000,
    conda:
        "../envs/cpd.yaml"
    script:
        "../scripts/paper_comparison.py"


rule score_unseen:
    input:
        configured,
        **unseen_inputs(),
    output:
        table=UNSEEN_TABLE["table"],
        markdown=UNSEEN_TABLE["markdown"],
        html=report(
            UNSEEN_TABLE["html"],
            caption="../report/table_unseen.rst",
            category="Tables",
            subcategory="Unseen objects",
            labels={"table": "unseen"},
        ),
    params:
        scale=SCALE,
        policies=list(unseen_policy_models()),
        objects=list(CONFIG.unseen_objects),
        eval=SECTION["eval"],
        physics=SECTION["physics"],
        code=code_of("score_unseen"),
    log:
        log_path("score_unseen", "unseen"),
    benchmark:
        benchmark_path("score_unseen", "unseen")
    threads: 1
    resources:
        mem_mb=2000,
    conda:
        "../envs/cpd.yaml"
    script:
        "../scripts/score_unseen.py"


rule figure_scores_replay:
    input:
        configured,
        scores=figure_score_runs,
    output:
        report(
            FIGURE["scores_replay"],
            caption="../report/score_matrix.rst",
            category="Figures",
            subcategory="Score matrices",
            labels={"strategy": "{strategy}", "M": "{M}"},
        ),
    wildcard_constraints:
        strategy="|".join(REPLAY_STRATEGIES),
    params:
        figure="score_matrix",
        score_limit=SCORE_LIMIT_DEG,
        title="{strategy}, M = {M} episodes",
        stream=list(CONFIG.objects),
        code=code_of("figure_scores_replay"),
    log:
        log_path("figure_scores", "{strategy}_M{M}"),
    benchmark:
        benchmark_path("figure_scores", "{strategy}_M{M}")
    threads: 1
    resources:
        mem_mb=1000,
    conda:
        "../envs/cpd.yaml"
    script:
        "../scripts/figures.py"


rule figure_scores_baseline:
    input:
        configured,
        scores=figure_score_runs,
    output:
        report(
            FIGURE["scores_baseline"],
            caption="../report/score_matrix.rst",
            category="Figures",
            subcategory="Score matrices",
            labels={"strategy": "{strategy}", "M": "any"},
        ),
    wildcard_constraints:
        strategy="|".join(STREAM_WITHOUT_M),
    params:
        figure="score_matrix",
        score_limit=SCORE_LIMIT_DEG,
        title="{strategy}",
        stream=list(CONFIG.objects),
        code=code_of("figure_scores_baseline"),
    log:
        log_path("figure_scores", "{strategy}"),
    benchmark:
        benchmark_path("figure_scores", "{strategy}")
    threads: 1
    resources:
        mem_mb=1000,
    conda:
        "../envs/cpd.yaml"
    script:
        "../scripts/figures.py"


rule figure_avg_vs_memory:
    input:
        configured,
        **avg_vs_memory_inputs(),
    output:
        report(
            FIGURE["avg_vs_memory"],
            caption="../report/avg_vs_memory.rst",
            category="Figures",
            subcategory="Memory size",
        ),
    params:
        figure="avg_vs_memory",
        strategies=list(CONFIG.strategies),
        replay=REPLAY_STRATEGIES,
        memory_sizes=list(CONFIG.memory_sizes),
        runs=CONFIG.runs,
        stream=list(CONFIG.objects),
        code=code_of("figure_avg_vs_memory"),
    log:
        log_path("figure_avg_vs_memory", "avg_vs_memory"),
    benchmark:
        benchmark_path("figure_avg_vs_memory", "avg_vs_memory")
    threads: 1
    resources:
        mem_mb=1000,
    conda:
        "../envs/cpd.yaml"
    script:
        "../scripts/figures.py"


rule figure_learning_curves:
    input:
        configured,
        curves=candidates("evaluations"),
        selection=SELECTED["selection"],
    output:
        report(
            FIGURE["learning_curves"],
            caption="../report/learning_curves.rst",
            category="Figures",
            subcategory="Expert learning curves",
            labels={"object": "{object}"},
        ),
    params:
        figure="learning_curves",
        seeds=list(CONFIG.expert_seeds),
        code=code_of("figure_learning_curves"),
    log:
        log_path("figure_learning_curves", "{object}"),
    benchmark:
        benchmark_path("figure_learning_curves", "{object}")
    threads: 1
    resources:
        mem_mb=1000,
    conda:
        "../envs/cpd.yaml"
    script:
        "../scripts/figures.py"
