"""After a killed Snakemake: the advice, checked against what Snakemake itself does."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
from conftest import SMOKE, SNAKEMAKE, snakemake

from cpd.recovery import command_line, incomplete_outputs, killed_run_advice, lock_files

TINY = """
rule a:
    output: "out.txt"
    params: pause=config.get("pause", 60)
    shell: "echo partial > {output}; sleep {params.pause}; echo done >> {output}"
"""


def kill_mid_job(directory: Path, *args: str) -> None:
    """Run ``TINY`` (``Snakefile.tiny``) with ``args``; kill -9 it and its job once begun."""
    (directory / "Snakefile.tiny").write_text(TINY)
    run = subprocess.Popen(
        [*SNAKEMAKE, "-s", "Snakefile.tiny", "-j1", *args, "out.txt"],
        cwd=directory,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.monotonic() + 60
    while not (directory / "out.txt").exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    os.killpg(run.pid, signal.SIGKILL)
    run.wait()


def tiny(directory: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [*SNAKEMAKE, "-s", "Snakefile.tiny", "-j1", "out.txt", *args],
        cwd=directory,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


@pytest.mark.slow
def test_a_run_killed_under_rerun_incomplete_recovers_as_advised(tmp_path: Path) -> None:
    """Snakemake's next plain command refuses with IncompleteFilesException, which
    --unlock alone does not clear; the advice's two commands do."""
    kill_mid_job(tmp_path, "--rerun-incomplete")
    assert incomplete_outputs(tmp_path) == ["out.txt"] and lock_files(tmp_path)
    plain = tiny(tmp_path)
    assert plain.returncode != 0 and "IncompleteFilesException" in plain.stdout + plain.stderr
    command = "snakemake -s Snakefile.tiny -j1 out.txt"
    advice = killed_run_advice(tmp_path, rerun_incomplete=False, command=command)
    assert advice is not None and "1 output(s) of its running jobs are marked incomplete" in advice
    assert f"1. {command} --unlock; 2. {command} --rerun-incomplete" in advice
    assert killed_run_advice(tmp_path, rerun_incomplete=True, command=command) is None
    for step in ("--unlock", "--rerun-incomplete"):
        result = tiny(tmp_path, step, "--config", "pause=0")  # the rebuilt job need not wait
        assert result.returncode == 0, result.stdout + result.stderr
    assert (tmp_path / "out.txt").read_text() == "partial\ndone\n"
    assert killed_run_advice(tmp_path, rerun_incomplete=False, command=command) is None


@pytest.mark.slow
def test_the_workflow_says_how_to_recover_before_snakemake_refuses(workflow_copy: Path) -> None:
    """A killed run's leftovers in the workflow's directory: the first lines say what to run."""
    kill_mid_job(workflow_copy)
    result = snakemake(workflow_copy, "-n", "--configfile", SMOKE)
    assert "cpd: a Snakemake that ran here was killed" in result.stdout, result.stdout[-3000:]
    assert f"1. snakemake -n --configfile {SMOKE} --unlock; 2. snakemake" in result.stdout


def test_the_command_is_shown_as_typed() -> None:
    assert command_line(["/x/__main__.py", "-j2", "a b"]) == "snakemake -j2 'a b'"
    assert command_line([".venv/bin/snakemake", "-n"]) == ".venv/bin/snakemake -n"
