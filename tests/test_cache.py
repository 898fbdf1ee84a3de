"""The output cache: keys, entries, and the A -> B -> A round trip of real smoke runs."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest
import yaml
from conftest import SMOKE, SMOKE_RESULTS, copy_workflow, snakemake

from cpd.cache import OutputCache, job_key

TABLE = f"{SMOKE_RESULTS}/tables/cpd_M100.csv"


def test_key_depends_on_settings_and_input_bytes_not_on_paths(tmp_path: Path) -> None:
    a, b = tmp_path / "a.bin", tmp_path / "elsewhere" / "b.bin"
    b.parent.mkdir()
    a.write_bytes(b"demos")
    b.write_bytes(b"demos")
    key = job_key("distill", {"run": "0"}, {"lr": 1.0, "checkpoint_dir": "r/a.ckpt"}, [a])
    assert key == job_key("distill", {"run": "0"}, {"lr": 1.0, "checkpoint_dir": "s/b.ckpt"}, [b])
    assert key != job_key("distill", {"run": "0"}, {"lr": 0.5}, [a])
    assert key != job_key("distill", {"run": "1"}, {"lr": 1.0}, [a])
    b.write_bytes(b"other")
    assert key != job_key("distill", {"run": "0"}, {"lr": 1.0}, [b])


def test_store_restore_and_prune(tmp_path: Path) -> None:
    cache = OutputCache(tmp_path / "cache")
    out = tmp_path / "out" / "model.zip"
    out.parent.mkdir()
    out.write_bytes(b"weights")
    assert not cache.restore("ab" * 32, [out])
    cache.store("ab" * 32, [out], "train_expert")
    out.unlink()
    assert cache.restore("ab" * 32, [out]) and out.read_bytes() == b"weights"
    assert cache.prune(older_than_days=1) == (0, 0)
    removed, freed = cache.prune(older_than_days=-1)
    assert removed == 1 and freed > len(b"weights")
    assert not cache.restore("ab" * 32, [out])


def _restored(directory: Path) -> int:
    return sum("restored" in p.read_text() for p in (directory / "logs").rglob("*.log"))


@pytest.mark.slow
def test_config_a_then_b_then_a_restores_from_the_cache(tmp_path: Path) -> None:
    cache = tmp_path / "cache"
    (tmp_path / "checkout1").mkdir()
    (tmp_path / "checkout2").mkdir()
    first = copy_workflow(tmp_path / "checkout1")
    config_b = yaml.safe_load((first / SMOKE).read_text())
    config_b["distill"]["lr"] = 0.5
    (first / "b.yaml").write_text(yaml.safe_dump(config_b))

    def build(directory: Path, *configs: str) -> float:
        start = time.monotonic()
        args = [arg for c in configs for arg in ("--configfile", c)]
        result = snakemake(directory, "-j2", TABLE, *args, timeout=1500, cache=cache)
        assert result.returncode == 0, result.stdout[-4000:]
        return time.monotonic() - start

    build(first, SMOKE)
    table_a = (first / TABLE).read_bytes()
    build(first, SMOKE, "b.yaml")
    assert (first / TABLE).read_bytes() != table_a
    again_s = build(first, SMOKE)
    assert (first / TABLE).read_bytes() == table_a
    assert _restored(first) > 0

    second = copy_workflow(tmp_path / "checkout2")  # another checkout, same cache
    build(second, SMOKE)
    assert (second / TABLE).read_bytes() == table_a
    trained = list((second / "logs" / "smoke" / "train_expert").rglob("*.log"))
    assert trained and all("restored" in p.read_text() for p in trained)
    print(json.dumps({"second_A_s": round(again_s, 1)}))
