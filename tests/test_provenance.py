"""Hashes, provenance records, atomic writes and the manifest."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from cpd.store.lineage import made_from_as_recorded
from cpd.store.provenance import (
    atomic_path,
    canonical,
    config_hash,
    make_provenance,
    package_versions,
    set_aside_stale,
    sha256_file,
    write_json,
    write_manifest,
)


def test_config_hash_ignores_key_order() -> None:
    a = {"ppo": {"n_steps": 100, "lr": 0.001}, "seed": 1}
    b = {"seed": 1, "ppo": {"lr": 0.001, "n_steps": 100}}
    assert config_hash(a) == config_hash(b)
    assert repr(canonical(a)) == repr(canonical(b))
    assert config_hash(a) != config_hash({**a, "seed": 2})


def test_provenance_records_inputs_and_flattens(tmp_path: Path) -> None:
    upstream = tmp_path / "experts" / "model.zip"
    upstream.parent.mkdir()
    upstream.write_bytes(b"weights")
    at = tmp_path / "demos" / "cube.h5"
    record = make_provenance("demos", {"episodes": 2}, "c0de", seed=3, inputs=[upstream], at=at)
    # Relative to the record's own file: the same bytes in any results tree.
    assert record.inputs == {"../experts/model.zip": hashlib.sha256(b"weights").hexdigest()}
    with pytest.raises(ValueError, match="at="):
        make_provenance("demos", {}, "c0de", inputs=[upstream])
    assert record.config_hash == config_hash({"episodes": 2})
    flat = record.attributes()
    assert all(isinstance(v, str | int) for v in flat.values())
    assert flat["seed"] == 3 and json.loads(flat["config"]) == {"episodes": 2}
    assert "seed" not in make_provenance("select", {}, "c0de").attributes()


def test_package_versions_include_the_stack() -> None:
    versions = package_versions()
    assert versions["torch"].startswith("2.13")
    assert package_versions(["no-such-distribution"]) == {"no-such-distribution": "not installed"}


def test_atomic_path_leaves_nothing_on_failure(tmp_path: Path) -> None:
    target = tmp_path / "sub" / "table.csv"
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("killed")
    assert not target.exists() and list(target.parent.iterdir()) == []
    with atomic_path(target) as tmp:
        tmp.write_text("whole")
    assert target.read_text() == "whole" and list(target.parent.iterdir()) == [target]


def test_manifest_lists_sha256_of_every_file(tmp_path: Path) -> None:
    files = [tmp_path / "b.txt", tmp_path / "a.txt"]
    for i, f in enumerate(files):
        f.write_text(str(i))
    write_manifest(tmp_path / "manifest.json", files)
    entries = json.loads((tmp_path / "manifest.json").read_text())["files"]
    assert list(entries) == sorted(str(f) for f in files)
    assert entries[str(files[0])] == {"sha256": sha256_file(files[0]), "bytes": 1}


def test_atomic_path_gives_results_the_umask_mode(tmp_path: Path) -> None:
    target = tmp_path / "result.csv"
    with atomic_path(target) as tmp:
        tmp.write_text("a,b\n")
    mask = os.umask(0)
    os.umask(mask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~mask


def test_a_failing_job_writes_its_traceback_to_its_log(tmp_path: Path) -> None:
    log = tmp_path / "logs" / "job.log"
    code = (
        "from cpd.store.provenance import log_to\n"
        f"log_to({str(log)!r})\n"
        "raise FileNotFoundError('results/demos/cube.h5 is missing')\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode != 0
    assert "FileNotFoundError" in result.stderr  # the terminal still sees it
    text = log.read_text()
    assert "job failed" in text and "Traceback" in text
    assert "results/demos/cube.h5 is missing" in text


def test_a_killed_writers_temporary_file_is_removed_by_the_next_write(tmp_path: Path) -> None:
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True
    )
    debris = tmp_path / f".table.csv.{dead.stdout.strip()}.abc123.tmp"
    debris.write_text("half")
    live = tmp_path / f".table.csv.{os.getpid()}.def456.tmp"  # a writer still at work
    live.write_text("busy")
    write_json(tmp_path / "table.csv", {"ok": True})
    assert not debris.exists() and live.exists()


def test_scene_directories_of_killed_processes_are_removed(tmp_path: Path) -> None:
    import tempfile

    from cpd.sim.scene import Scene

    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True
    )
    orphan = Path(tempfile.gettempdir()) / f"cpd-sim-{dead.stdout.strip()}-xyz"
    orphan.mkdir()
    Scene(None, 0.0004).close()
    assert not orphan.exists()


def _table_made_from(runs: list[str]) -> None:
    """A table under results/tables whose sidecar records ``runs`` as its inputs."""
    for run in runs:
        Path(run).parent.mkdir(parents=True, exist_ok=True)
        Path(run).write_text("score\n1\n")
    Path("results/tables").mkdir(parents=True, exist_ok=True)
    Path("results/tables/cpd_M100.csv").write_text("table\n")
    sidecar = Path("results/tables/cpd_M100.json")
    record = make_provenance("table_cpd", {}, "c0de", inputs=runs, at=sidecar)
    sidecar.write_text(json.dumps({"provenance": record.to_dict()}))


def test_a_table_is_set_aside_only_when_what_it_was_made_from_is_gone(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    made = ["results/cpd/Naive/run0/scores.csv", "results/cpd/Naive/run1/scores.csv"]
    _table_made_from(made)
    # Another config would make it from one more run, not there yet: not stale.
    wanted = {"results/tables/cpd_M100.csv": [*made, "results/cpd/Naive/run2/scores.csv"]}
    assert set_aside_stale(made_from_as_recorded(wanted)) == []
    assert Path("results/tables/cpd_M100.csv").is_file()
    # A run it was made from is gone: stale, whatever the config lists.
    Path(made[0]).unlink()
    assert set_aside_stale(made_from_as_recorded(wanted)) == ["results/tables/cpd_M100.csv"]
    assert Path("results/tables/cpd_M100.csv.stale").is_file()


def test_an_output_without_a_record_is_judged_by_the_configs_inputs(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    Path("out.csv").write_text("x\n")
    Path("kept.csv").write_text("x\n")
    assert set_aside_stale(made_from_as_recorded({"out.csv": ["kept.csv"]})) == []
    assert set_aside_stale(made_from_as_recorded({"out.csv": ["gone.csv"]})) == ["out.csv"]
