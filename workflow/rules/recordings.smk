# Rerun recordings: one rollout of a policy on an object.


rule record_rollout:
    input:
        configured,
        model=policy_model,
    output:
        RECORDING,
    params:
        physics=SECTION["physics"],
        record=SECTION["record"],
        code=code_of("record_rollout"),
    log:
        log_path("record_rollout", "{policy}_{object}"),
    benchmark:
        benchmark_path("record_rollout", "{policy}_{object}")
    threads: 1
    resources:
        mem_mb=1000,
    conda:
        "../envs/cpd.yaml"
    script:
        "../scripts/record_rollout.py"
