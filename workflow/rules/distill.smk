# Stage 3: continual distillation of the experts into one student, one job per
# (strategy, M, loss, run), after the first experience they share (one job per loss
# and run). Paths, path helpers and input functions live in common.smk and
# common_cpd.smk.


rule distill_first:
    input:
        configured,
        demos=expand(DEMOS, object=CONFIG.objects),
    output:
        **FIRST,
    params:
        stream=list(CONFIG.objects),
        distill=relevant_distill_settings(FIRST_STRATEGY, SECTION["distill"]),
        eval=SECTION["eval"],
        physics=SECTION["physics"],
        code=code_of("distill_first"),
    log:
        log_path("distill", "first/{loss}/run{run}"),
    benchmark:
        benchmark_path("distill", "first/{loss}/run{run}")
    threads: 1
    resources:
        mem_mb=2000,
    conda:
        "../envs/cpd.yaml"
    script:
        "../scripts/distill_first.py"


rule distill_replay:
    input:
        configured,
        unpack(shared_first),
        demos=expand(DEMOS, object=CONFIG.objects),
    output:
        **CPD_RUN["replay"],
        students=students_after(CPD_RUN_DIR["replay"], CONFIG.objects),
    wildcard_constraints:
        strategy="|".join(REPLAY_STRATEGIES),
    params:
        strategy="{strategy}",
        memory_size="{M}",
        stream=list(CONFIG.objects),
        distill=distill_params,
        eval=SECTION["eval"],
        physics=SECTION["physics"],
        code=code_of("distill_replay"),
        strategy_file=strategy_file,
    log:
        log_path("distill", "{strategy}/M{M}/{loss}/run{run}"),
    benchmark:
        benchmark_path("distill", "{strategy}/M{M}/{loss}/run{run}")
    threads: 1
    resources:
        mem_mb=4000,
    conda:
        "../envs/cpd.yaml"
    script:
        "../scripts/distill.py"


rule distill_baseline:
    input:
        configured,
        unpack(shared_first),
        demos=expand(DEMOS, object=CONFIG.objects),
    output:
        **CPD_RUN["baseline"],
        students=students_after(CPD_RUN_DIR["baseline"], CONFIG.objects),
    wildcard_constraints:
        strategy="|".join(STREAM_WITHOUT_M),
    params:
        strategy="{strategy}",
        memory_size=None,
        stream=list(CONFIG.objects),
        distill=distill_params,
        eval=SECTION["eval"],
        physics=SECTION["physics"],
        code=code_of("distill_baseline"),
        strategy_file=strategy_file,
    log:
        log_path("distill", "{strategy}/{loss}/run{run}"),
    benchmark:
        benchmark_path("distill", "{strategy}/{loss}/run{run}")
    threads: 1
    resources:
        mem_mb=4000,
    conda:
        "../envs/cpd.yaml"
    script:
        "../scripts/distill.py"


rule distill_joint:
    input:
        configured,
        demos=expand(DEMOS, object=CONFIG.objects),
    output:
        **CPD_RUN["joint"],
        students=students_after(CPD_RUN_DIR["joint"], ["joint"]),
    params:
        strategy="Joint",
        memory_size=None,
        stream=list(CONFIG.objects),
        distill=relevant_distill_settings("Joint", SECTION["distill"]),
        eval=SECTION["eval"],
        physics=SECTION["physics"],
        code=code_of("distill_joint"),
    log:
        log_path("distill", "Joint/{loss}/run{run}"),
    benchmark:
        benchmark_path("distill", "Joint/{loss}/run{run}")
    threads: 1
    resources:
        mem_mb=4000,
    conda:
        "../envs/cpd.yaml"
    script:
        "../scripts/distill.py"
