"""The Snakemake workflow: lint, dry runs, and the smoke chain end to end (slow)."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import MANIFEST, REPO, SMOKE, SMOKE_RESULTS, copy_workflow, snakemake

from cpd.config import check_config, load_config
from cpd.demos.format import load_demos, read_provenance
from cpd.store.provenance import sha256_file

RERUN = str(Path(sys.executable).with_name("rerun"))  # installed by rerun-sdk beside python


def job_counts(output: str) -> dict[str, int]:
    """The ``Job stats`` table of a dry run as {rule: count}."""
    table = output.split("Job stats:", 1)[1].split("total", 1)[0]
    return {m[1]: int(m[2]) for m in re.finditer(r"^(\w+)\s+(\d+)\s*$", table, re.M)}


def test_snakemake_lint_is_clean() -> None:
    result = snakemake(REPO, "--lint")
    assert result.returncode == 0, result.stdout
    assert "Lints for" not in result.stdout


def test_ruff_is_clean() -> None:
    for args in (["check", "."], ["format", "--check", "."]):
        result = subprocess.run(
            [sys.executable, "-m", "ruff", *args], cwd=REPO, capture_output=True, text=True
        )
        assert result.returncode == 0, result.stdout + result.stderr


def test_default_target_dry_run(workflow_copy: Path) -> None:
    result = snakemake(workflow_copy, "-n")
    assert result.returncode == 0, result.stdout
    config = load_config(workflow_copy / "config.yaml")
    objects, seeds = len(config["objects"]), len(config["expert_seeds"])
    counts = job_counts(result.stdout)
    assert counts["train_expert"] == objects * seeds
    assert config["expert_method"] == "gait_residual" and counts["search_gait"] == objects * seeds
    for rule in ("select_expert", "sample_demos", "evaluate_expert"):
        assert counts[rule] == objects
    memory_sizes = len(config["memory_sizes"])
    students = sum(memory_sizes if s.startswith("Replay") else 1 for s in config["strategies"])
    assert counts["record_rollout"] == objects * (1 + students)  # every expert and final student
    assert counts["table_cpd"] == memory_sizes
    assert counts["manifest"] == 1


def test_slurm_profile_dry_run_places_jobs(workflow_copy: Path) -> None:
    result = snakemake(workflow_copy, "-n", "--profile", "workflow/profiles/slurm")
    assert result.returncode == 0, result.stdout
    assert job_counts(result.stdout)["train_expert"] == 5 * 20
    assert "runtime=1440" in result.stdout  # paper-scale experts run in 24 h slices


def result_files(directory: Path) -> list[Path]:
    return sorted(p for p in (directory / SMOKE_RESULTS).rglob("*") if p.is_file())


TABLE = f"{SMOKE_RESULTS}/tables/cpd_M100.csv"


def smoke_config(directory: Path) -> dict:
    """The smoke config as the workflow merges it: config.yaml, then the overlay."""
    return check_config([directory / "config.yaml", directory / SMOKE])


UPSTREAM = {"search_gait", "train_expert", "select_expert", "sample_demos", "evaluate_expert"}


@pytest.mark.slow
def test_smoke_builds_every_result_with_provenance(smoke_tree: Path) -> None:
    results = smoke_tree / SMOKE_RESULTS
    config = smoke_config(smoke_tree)
    assert not (smoke_tree / "results").exists()  # the default scale's tree is untouched
    for pointer in results.glob("experts/*/*.ckpt/latest.json"):
        assert json.loads(pointer.read_text())["steps"] == config["ppo"]["total_timesteps"]
    for name in config["objects"]:
        selection = json.loads((results / "experts" / name / "selected.json").read_text())
        assert selection["seed"] in config["expert_seeds"]
        # Every seed's kept checkpoints (at most top_k), re-scored on the selection episodes.
        seeds = [c["seed"] for c in selection["candidates"]]
        assert sorted(set(seeds)) == sorted(config["expert_seeds"])
        assert max(seeds.count(s) for s in seeds) <= config["selection"]["top_k"]
        assert selection["episodes"] == config["selection"]["episodes"]
        assert selection["steps"] in {c["steps"] for c in selection["candidates"]}
        model = results / "experts" / name / "selected_model.zip"
        demos_path = results / "demos" / f"{name}.h5"
        demos = load_demos(demos_path)
        clock = 2 * len(config["physics"]["gait_clock"])  # sin, cos per period
        assert demos.n_episodes == config["demos"]["episodes"]
        assert demos.obs.shape[1] == 262 + clock
        provenance = read_provenance(demos_path)
        assert provenance["expert_model_sha256"] == sha256_file(model)
        assert provenance["seed"] == config["demos"]["seed"]
        assert {"config_hash", "code_hash", "versions"} <= set(provenance)
    recordings = sorted((results / "recordings").glob("*.rrd"))
    assert {p.name for p in recordings} >= {"expert_cube.rrd", "student-Naive_cube.rrd"}
    for recording in recordings[:2]:
        verify = subprocess.run([RERUN, "rrd", "verify", str(recording)], check=False)
        assert verify.returncode == 0

    table = (smoke_tree / TABLE).read_text().splitlines()
    assert table[0].split(",") == ["experience", *config["strategies"]]
    assert [row.split(",")[0] for row in table[1:]] == [*config["objects"], "Avg"]

    experts = (results / "tables" / "experts.csv").read_text().splitlines()
    assert experts[0].startswith("object,recipe,seed,steps,score,score_std,score_reference,")
    assert [row.split(",")[0] for row in experts[1:]] == config["objects"]
    comparison = (results / "tables" / "paper_comparison.md").read_text()
    assert "| Expert, reference physics |" in comparison
    assert "## Table III" in comparison
    findings = (results / "findings.md").read_text()
    assert "## 1. Naive forgets: **inconclusive** (smoke scale" in findings
    for page in (results / "tables").glob("*.md"):  # every table page names its scale
        assert "(scale: smoke" in page.read_text().splitlines()[0], page.name

    manifest = json.loads((results / "manifest.json").read_text())["files"]
    made = [
        p
        for p in result_files(smoke_tree)
        if p.name != "manifest.json"
        and not any(".ckpt" in part for part in p.parts)  # checkpoints and their locks
    ]
    assert sorted(manifest) == sorted(str(p.relative_to(smoke_tree)) for p in made)
    for path, entry in manifest.items():
        assert entry["sha256"] == sha256_file(smoke_tree / path)


@pytest.mark.slow
def test_smoke_reruns_only_what_changed(smoke_tree: Path) -> None:
    start = time.monotonic()
    result = snakemake(smoke_tree, "-n", MANIFEST, "--configfile", SMOKE)
    assert "Nothing to be done" in result.stdout, result.stdout
    assert time.monotonic() - start < 30

    # Reordered keys rerun nothing.
    changed = smoke_config(smoke_tree)
    changed["ppo"] = dict(reversed(changed["ppo"].items()))
    (smoke_tree / "changed.yaml").write_text(json.dumps(changed))
    result = snakemake(smoke_tree, "-n", MANIFEST, "--configfile", "changed.yaml")
    assert "Nothing to be done" in result.stdout, result.stdout

    # A distillation setting reruns distillation and what follows, no expert or demo.
    changed["distill"]["epochs"] += 1
    (smoke_tree / "changed.yaml").write_text(json.dumps(changed))
    result = snakemake(smoke_tree, "-n", MANIFEST, "--configfile", "changed.yaml")
    counts = job_counts(result.stdout)
    assert counts["distill_replay"] == 4 and not UPSTREAM & set(counts), counts
    assert counts["distill_first"] == 1, counts  # kl run 0, shared by 7 of the 8 strategies

    # More demo episodes rerun demos and distillation, but no expert.
    changed["demos"]["episodes"] += 1
    (smoke_tree / "changed.yaml").write_text(json.dumps(changed))
    result = snakemake(smoke_tree, "-n", MANIFEST, "--configfile", "changed.yaml")
    counts = job_counts(result.stdout)
    assert counts["sample_demos"] == 2 and "train_expert" not in counts, counts

    # A PPO setting reruns every expert and everything downstream.
    changed["ppo"]["learning_rate"] = 3e-4
    (smoke_tree / "changed.yaml").write_text(json.dumps(changed))
    counts = job_counts(
        snakemake(smoke_tree, "-n", MANIFEST, "--configfile", "changed.yaml").stdout
    )
    assert counts["train_expert"] == 4 and counts["table_cpd"] == 1, counts
    assert "search_gait" not in counts, counts

    # A gait setting reruns the gait searches and the experts over them.
    changed["gait"]["sigma"] = 0.5
    (smoke_tree / "changed.yaml").write_text(json.dumps(changed))
    counts = job_counts(
        snakemake(smoke_tree, "-n", MANIFEST, "--configfile", "changed.yaml").stdout
    )
    assert counts["search_gait"] == 4 and counts["train_expert"] == 4, counts


@pytest.mark.slow
def test_smoke_table_is_byte_identical_when_rebuilt_from_scratch(
    smoke_tree: Path, tmp_path: Path
) -> None:
    """Same config and seeds: a fresh tree gives the same demonstrations and tables."""
    fresh = copy_workflow(tmp_path)
    result = snakemake(fresh, "-j2", TABLE, "--configfile", SMOKE, timeout=1500)
    assert result.returncode == 0, result.stdout[-5000:]
    assert (fresh / TABLE).read_bytes() == (smoke_tree / TABLE).read_bytes()
    for name in smoke_config(smoke_tree)["objects"]:
        first = load_demos(smoke_tree / SMOKE_RESULTS / "demos" / f"{name}.h5")
        again = load_demos(fresh / SMOKE_RESULTS / "demos" / f"{name}.h5")
        assert (first.obs == again.obs).all() and (first.actions == again.actions).all()


def test_readme_front_door_matches_ci() -> None:
    readme = (REPO / "README.md").read_text()
    first_block = readme.split("```bash\n", 1)[1].split("```", 1)[0]
    run, test = first_block.strip().splitlines()
    assert run.endswith("snakemake -j2 results/tables/cpd_M100.csv") and ".venv" in run
    assert test.endswith("pytest")
    assert test in (REPO / ".ci" / "run").read_text().splitlines()


@pytest.mark.parametrize(
    ("target", "message"),
    [
        ("results/tables/cpd_M7.csv", "M '7' is not in the config's memory_sizes (10, 100, 1000)"),
        (
            "results/experts/sphere/seed0/meta.json",
            "object 'sphere' is not in the config's objects",
        ),
        ("results/experts/cube/seed9/meta.json", "seed '9' is not in the config's expert_seeds"),
    ],
)
def test_targets_outside_the_config_are_refused(workflow_copy: Path, target: str, message: str):
    result = snakemake(workflow_copy, "-n", target)
    assert result.returncode != 0
    assert message in result.stdout
    assert "Job stats" not in result.stdout


def _snapshot(directory: Path) -> dict[str, tuple[int, int]]:
    """Every file outside Snakemake's own metadata, with its size and modification time."""
    return {
        str(p.relative_to(directory)): (p.stat().st_size, p.stat().st_mtime_ns)
        for p in directory.rglob("*")
        if p.is_file() and ".snakemake" not in p.parts
    }


@pytest.mark.slow
def test_a_dry_run_and_cpd_plan_change_nothing_but_say_what_is_stale(
    smoke_tree: Path, tmp_path: Path
) -> None:
    tree = tmp_path / "tree"
    shutil.copytree(smoke_tree, tree, symlinks=True)
    (tree / SMOKE_RESULTS / "experts/cube/selected_model.zip").unlink()
    before = _snapshot(tree)
    result = snakemake(tree, "-n", TABLE, "--configfile", SMOKE)
    assert result.returncode == 0, result.stdout[-3000:]
    assert f"{TABLE}: made from inputs that are gone; a real run would move it to" in result.stdout
    assert "this dry run changed nothing" in result.stdout
    cpd = str(Path(sys.executable).with_name("cpd"))
    plan = subprocess.run(
        [cpd, "plan", "-j2", TABLE, "--configfile", SMOKE],
        cwd=tree,
        capture_output=True,
        text=True,
        check=False,
    )
    assert plan.returncode == 0, plan.stderr
    assert "stale output(s) a real run would set aside and rebuild" in plan.stdout
    assert TABLE in plan.stdout.rsplit("not priced:", 1)[1]
    assert _snapshot(tree) == before
    assert not list(tree.rglob("*.stale"))


def test_parsing_the_workflow_imports_nothing_heavy() -> None:
    """Every dry run and cluster job parses the rule files: their imports stay light."""
    files = [REPO / "Snakefile", *sorted((REPO / "workflow/rules").glob("*.smk"))]
    statement = re.compile(r"^(?:from \S+ import (?:\([^)]*\)|.+)|import \S+)$", re.M)
    imports = sorted({m[0] for path in files for m in statement.finditer(path.read_text())})
    heavy = ("torch", "stable_baselines3", "gymnasium", "h5py", "matplotlib", "pybullet")
    code = "\n".join([*imports, "import sys", f"print([m for m in {heavy!r} if m in sys.modules])"])
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=REPO
    )
    assert len(imports) > 5 and result.stdout.strip() == "[]", (imports, result.stdout)


@pytest.mark.slow
def test_a_recomputed_expert_and_continual_run_give_the_same_bytes(
    smoke_tree: Path, tmp_path: Path
) -> None:
    """Equal inputs, equal bytes: only timing.json (wall times) may differ, so a refused
    cache entry recomputes its job and every job below it restores."""
    tree = tmp_path / "tree"
    shutil.copytree(smoke_tree, tree, symlinks=True)
    jobs = {  # the run first: forcing the expert first would make the run's inputs newer
        f"{SMOKE_RESULTS}/cpd/Naive/kl/run0": "scores.csv",
        f"{SMOKE_RESULTS}/experts/cube/seed0": "meta.json",
    }
    shutil.rmtree(tree / f"{SMOKE_RESULTS}/experts/cube/seed0.ckpt")  # a fresh training
    for job, output in jobs.items():
        result = snakemake(tree, "-j2", "--force", f"{job}/{output}", "--configfile", SMOKE)
        assert result.returncode == 0, result.stdout[-3000:]
        assert result.stdout.count("localrule ") == 1, result.stdout[-3000:]
        compared = [p for p in (smoke_tree / job).iterdir() if p.name != "timing.json"]
        assert len(compared) >= 4
        for before in compared:
            after = tree / job / before.name
            assert after.read_bytes() == before.read_bytes(), after
