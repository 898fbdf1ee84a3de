# The sha256 of every result, for checking a copy of results/ or comparing runs.


rule manifest:
    input:
        part1_results(),
        cpd_results(),
        student_recordings(),
        cpd_run_outputs(),
    output:
        MANIFEST,
    params:
        code=code_of("manifest"),
    log:
        log_path("manifest", "manifest"),
    benchmark:
        benchmark_path("manifest", "manifest")
    threads: 1
    resources:
        mem_mb=500,
    conda:
        "../envs/cpd.yaml"
    script:
        "../scripts/write_manifest.py"
