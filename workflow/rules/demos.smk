# Stage 2: demonstrations of each selected expert (stochastic actions, HDF5).


rule sample_demos:
    input:
        configured,
        **SELECTED,
    output:
        DEMOS,
    params:
        demos=SECTION["demos"],
        physics=SECTION["physics"],
        code=code_of("sample_demos"),
    log:
        log_path("sample_demos", "{object}"),
    benchmark:
        benchmark_path("sample_demos", "{object}")
    threads: 1
    resources:
        mem_mb=2000,
    conda:
        "../envs/cpd.yaml"
    script:
        "../scripts/sample_demos.py"
