"""The ``cpd`` command: verify, lineage, rollout on a real smoke tree; its error paths."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import SMOKE_RESULTS

from cpd.cli import main, model_physics
from cpd.store.lineage import lineage, render, verify

CPD = str(Path(sys.executable).with_name("cpd"))  # the console script beside python


def test_help_names_every_subcommand() -> None:
    result = subprocess.run([CPD, "--help"], capture_output=True, text=True, check=True)
    for command in ("verify", "lineage", "rollout", "plan", "diff", "check-config", "set-aside"):
        assert command in result.stdout


@pytest.mark.parametrize(
    ("manifest", "message"),
    [
        ('{"files": {"r/a.csv": 5}}', "entry 'r/a.csv' is 5, not {'sha256': ...}"),
        ('{"files": [1]}', "expected an object with a 'files' mapping"),
        ("not json", "manifest.json: not JSON"),
    ],
)
def test_verify_names_a_malformed_manifest(tmp_path: Path, capsys, manifest: str, message: str):
    (tmp_path / "r").mkdir()
    (tmp_path / "r" / "manifest.json").write_text(manifest)
    assert main(["verify", str(tmp_path / "r")]) == 2  # an unreadable input: an error
    assert message in capsys.readouterr().err


def test_lineage_refuses_paths_outside_the_workflow_and_non_artifacts(
    tmp_path: Path, capsys
) -> None:
    outside = tmp_path / "elsewhere.csv"
    outside.write_text("a\n")
    (tmp_path / "work").mkdir()
    assert main(["lineage", str(outside), "--root", str(tmp_path / "work")]) == 2
    assert "is outside the workflow directory" in capsys.readouterr().err
    note = tmp_path / "work" / "notes.txt"
    note.write_text("x\n")
    assert main(["lineage", str(note), "--root", str(tmp_path / "work")]) == 2
    assert "has no provenance record" in capsys.readouterr().err


def test_set_aside_lists_then_removes_corrupt_and_stale_files(tmp_path: Path, capsys) -> None:
    results = tmp_path / "results"
    (results / "demos").mkdir(parents=True)
    (results / "demos" / "cube.h5.corrupt").write_bytes(b"x" * 2_000_000)
    (results / "tables.md.stale").write_text("old")
    (results / "demos" / "rect.h5").write_text("kept")
    assert main(["set-aside", str(results)]) == 0
    out = capsys.readouterr().out
    assert "cube.h5.corrupt (2.0 MB)" in out and "tables.md.stale" in out and "rect.h5" not in out
    assert main(["set-aside", str(results), "--remove"]) == 0
    assert sorted(p.name for p in results.rglob("*") if p.is_file()) == ["rect.h5"]


@pytest.fixture
def tree_copy(smoke_tree: Path, tmp_path: Path) -> Path:
    """A private copy of the smoke results to tamper with."""
    copy = tmp_path / "tree"
    shutil.copytree(smoke_tree / SMOKE_RESULTS, copy / SMOKE_RESULTS)
    return copy


@pytest.mark.slow
def test_verify_passes_on_a_clean_tree_and_names_each_fault(tree_copy: Path) -> None:
    results = tree_copy / SMOKE_RESULTS
    clean = verify(results)
    assert clean.ok and clean.checked > 50, clean.report()
    manifest = json.loads((results / "manifest.json").read_text())
    assert manifest["config"]["results_dir"] == SMOKE_RESULTS and len(manifest["config_hash"]) == 64
    assert {"commit", "dirty"} <= set(manifest)

    table = results / "tables" / "cpd_M100.csv"
    table.write_text(table.read_text() + "\n")
    (results / "tables" / "extra.csv").write_text("x\n")
    (results / "recordings" / "expert_cube.rrd").unlink()
    demos = results / "demos" / "cube.h5"
    demos.write_bytes(demos.read_bytes())  # same bytes: not a fault
    model = results / "experts" / "cube" / "selected_model.zip"
    model.write_bytes(model.read_bytes() + b"\0")  # demos were made from other bytes

    found = verify(results)
    assert not found.ok
    assert set(found.changed) == {
        f"{SMOKE_RESULTS}/tables/cpd_M100.csv",
        f"{SMOKE_RESULTS}/experts/cube/selected_model.zip",
    }
    assert found.unexpected == [f"{SMOKE_RESULTS}/tables/extra.csv"]
    assert found.missing == [f"{SMOKE_RESULTS}/recordings/expert_cube.rrd"]
    assert any("demos/cube.h5" in s and "selected_model.zip" in s for s in found.stale_inputs)
    assert main(["verify", str(results)]) == 1


@pytest.mark.slow
def test_lineage_of_a_table_reaches_runs_demos_and_experts(smoke_tree: Path) -> None:
    tree = lineage(f"{SMOKE_RESULTS}/tables/cpd_M100.csv", smoke_tree)
    assert tree.stage == "table_cpd" and tree.sha256
    runs = [child for child in tree.children if child.stage == "distill"]
    assert len(runs) >= 6  # one per strategy (runs: 1 in the smoke config)
    first_demos = next(child for child in runs[0].children if child.path.endswith("cube.h5"))
    assert first_demos.stage == "sample_demos" and first_demos.seed == 0
    # selected.json and selected_model.zip share one record, expanded once.
    selected = next(c for c in first_demos.children if c.stage == "select_expert" and c.children)
    experts = [c for c in selected.children if c.stage == "train_expert"]
    assert experts and all(c.config_hash and c.code_hash for c in experts)
    # Each expert is a residual over its gait (the smoke config's expert_method); a
    # seed's model and meta.json share one record, expanded once.
    expanded = [c for c in experts if not c.seen_before]
    for expert in expanded:
        gaits = [g for g in expert.children if g.stage == "search_gait"]
        assert [g.path for g in gaits] == [expert.path.rsplit("/", 1)[0] + "/gait.json"]
    text = render(tree)
    assert "(inputs shown above)" in text  # later runs share the demonstrations


@pytest.mark.slow
def test_rollout_uses_the_recorded_physics(smoke_tree: Path, tmp_path: Path, capsys) -> None:
    results = smoke_tree / SMOKE_RESULTS
    expert = results / "experts" / "cube" / "selected_model.zip"
    student = results / "cpd" / "Naive" / "kl" / "run0" / "student.zip"
    for model in (expert, student):
        assert model_physics(model)["bullet_time_step"] == 0.001
    out = tmp_path / "student.rrd"
    assert main(["rollout", str(student), "--object", "rect", "--record", str(out)]) == 0
    printed = capsys.readouterr().out
    assert '"bullet_time_step": 0.001' in printed and "mean score" in printed
    assert out.is_file() and out.stat().st_size > 0
    # The recording replays episode 0: the same score.
    evaluated = re.search(r"episode 0: score (\S+) deg", printed).group(1)
    assert re.search(r"recorded episode 0 to .* \(score (\S+) deg\)", printed).group(1) == evaluated
    assert main(["rollout", str(tmp_path / "none.zip"), "--object", "cube"]) == 2
