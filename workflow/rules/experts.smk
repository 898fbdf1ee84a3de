# Stage 1: PPO experts (plain, or a residual over a CMA-ES gait), several seeds per
# object, the selection of the best, and its scores (measured as students are: the
# tables' reference row).


rule search_gait:
    input:
        configured,
    output:
        **GAIT,
    params:
        gait=recipe_section("gait"),
        physics=recipe_section("physics"),
        code=code_of("search_gait"),
    log:
        log_path("search_gait", "{object}/seed{seed}"),
    benchmark:
        benchmark_path("search_gait", "{object}/seed{seed}")
    threads: 1
    resources:
        mem_mb=1000,
    conda:
        "../envs/cpd.yaml"
    script:
        "../scripts/search_gait.py"


rule train_expert:
    input:
        configured,
        unpack(expert_gait),
    output:
        **EXPERT,
    params:
        method=recipe_method,
        gait=recipe_section("gait"),
        ppo=recipe_section("ppo"),
        physics=recipe_section("physics"),
        top_k=SECTION["selection"]["top_k"],
        code=code_of("train_expert"),
        # Kept across attempts so that a killed job resumes; not an output, so
        # Snakemake never deletes it. train_expert removes it once done.
        checkpoint_dir=EXPERT_CHECKPOINTS,
    log:
        log_path("train_expert", "{object}/seed{seed}"),
    benchmark:
        benchmark_path("train_expert", "{object}/seed{seed}")
    threads: 1
    resources:
        mem_mb=2000,
    conda:
        "../envs/cpd.yaml"
    script:
        "../scripts/train_expert.py"


rule select_expert:
    input:
        configured,
        tops=candidates("top_models"),
    output:
        **SELECTED,
    params:
        seeds=list(CONFIG.expert_seeds),
        # At the physics the expert demonstrates in, on starts of selection's own.
        physics=SECTION["physics"],
        selection=SECTION["selection"],
        eval=SECTION["eval"],
        demos=SECTION["demos"],
        code=code_of("select_expert"),
    log:
        log_path("select_expert", "{object}"),
    benchmark:
        benchmark_path("select_expert", "{object}")
    threads: 1
    resources:
        mem_mb=500,
    conda:
        "../envs/cpd.yaml"
    script:
        "../scripts/select_expert.py"


rule evaluate_expert:
    input:
        configured,
        **SELECTED,
    output:
        **EXPERT_SCORES,
    params:
        eval=SECTION["eval"],
        physics=SECTION["physics"],
        code=code_of("evaluate_expert"),
    log:
        log_path("evaluate_expert", "{object}"),
    benchmark:
        benchmark_path("evaluate_expert", "{object}")
    threads: 1
    resources:
        mem_mb=1000,
    conda:
        "../envs/cpd.yaml"
    script:
        "../scripts/evaluate_expert.py"
