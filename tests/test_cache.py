"""The output cache: keys, entries, and the A -> B -> A round trip of real smoke runs."""

from __future__ import annotations

import hashlib
import json
import re
import shutil
import time
from pathlib import Path
from types import SimpleNamespace

import pytest
import yaml
from conftest import REPO, SMOKE, SMOKE_RESULTS, copy_workflow, snakemake

import cpd.store.cache
from cpd.store.cache import CACHE_ENV, OutputCache, UnreadableInputError, job_key, run_cached
from cpd.store.inputs import quarantine

TABLE = f"{SMOKE_RESULTS}/tables/cpd_M100.csv"


ENV = {"python": "3.11.9", "packages": {"torch": "2.13.0"}}


def _key(params=None, inputs=(), outputs=None, env=ENV, run="0") -> str:
    params = {"lr": 1.0} if params is None else params
    outputs = {"scores": "cpd/run0/scores.csv"} if outputs is None else outputs
    return job_key("distill", {"run": run}, params, {"demos": list(inputs)}, outputs, env)


def test_key_depends_on_settings_inputs_outputs_and_environment(tmp_path: Path) -> None:
    a, b = tmp_path / "a.bin", tmp_path / "elsewhere" / "b.bin"
    b.parent.mkdir()
    a.write_bytes(b"demos")
    b.write_bytes(b"demos")
    key = _key({"lr": 1.0, "checkpoint_dir": "r/a.ckpt"}, [a])
    assert key == _key({"lr": 1.0, "checkpoint_dir": "s/b.ckpt"}, [b])  # paths are not content
    assert key != _key({"lr": 0.5}, [a])
    assert key != _key(inputs=[a], run="1")
    assert key != _key(inputs=[a], outputs={"scores": "cpd/run0/other.csv"})
    assert key != _key(inputs=[a], env={**ENV, "packages": {"torch": "2.14.0"}})
    assert key != _key(inputs=[a], env={**ENV, "python": "3.11.10"})
    b.write_bytes(b"other")
    assert key != _key({"lr": 1.0}, [b])


def _outputs(tmp_path: Path) -> tuple[dict[str, Path], dict[str, str]]:
    out = tmp_path / "out"
    out.mkdir(exist_ok=True)
    (out / "scores.csv").write_text("score\n1\n")
    (out / "scores.json").write_text("{}\n")
    outputs = {"scores": out / "scores.csv", "meta": out / "scores.json"}
    return outputs, {"scores": "experts/cube/scores.csv", "meta": "experts/cube/scores.json"}


def test_store_restore_by_name_and_prune(tmp_path: Path) -> None:
    cache = OutputCache(tmp_path / "cache")
    outputs, names = _outputs(tmp_path)
    key = "ab" * 32
    assert not cache.restore(key, outputs, names)
    assert cache.store(key, outputs, names, "evaluate_expert")
    assert not cache.store(key, outputs, names, "evaluate_expert")  # published already
    for path in outputs.values():
        path.unlink()
    assert cache.restore(key, outputs, names)
    assert outputs["scores"].read_text() == "score\n1\n" and outputs["meta"].read_text() == "{}\n"
    swapped = {"scores": outputs["meta"], "meta": outputs["scores"]}
    swapped_names = {"scores": names["meta"], "meta": names["scores"]}
    assert not cache.restore(key, swapped, swapped_names)  # names checked: a miss, entry aside
    assert cache.verify() == (0, [])
    assert cache.prune(older_than_days=1) == (0, 0)
    removed, freed = cache.prune(older_than_days=-1)  # the set-aside entry
    assert removed == 1 and freed > 0


def test_an_altered_entry_is_a_miss_and_is_set_aside(tmp_path: Path) -> None:
    cache = OutputCache(tmp_path / "cache")
    outputs, names = _outputs(tmp_path)
    key = "cd" * 32
    cache.store(key, outputs, names, "evaluate_expert")
    stored = cache.entry(key) / "files" / names["scores"]
    stored.write_text("score\n2\n")
    checked, bad = cache.verify()
    assert checked == 1 and "sha256 differs" in bad[0][1] and "scores.csv" in bad[0][1]
    assert not cache.restore(key, outputs, names)
    assert outputs["scores"].read_text() == "score\n1\n"  # untouched
    assert not cache.entry(key).exists() and list((cache.directory / "corrupt").iterdir())
    assert cache.store(key, outputs, names, "evaluate_expert")  # fresh outputs replace it
    assert cache.restore(key, outputs, names)


def test_verify_remove_and_prune_of_a_killed_writer(tmp_path: Path) -> None:
    cache = OutputCache(tmp_path / "cache")
    outputs, names = _outputs(tmp_path)
    cache.store("ef" * 32, outputs, names, "train_expert")
    (cache.entry("ef" * 32) / "files" / names["meta"]).unlink()
    assert cache.verify(remove=True)[1] and not cache.entry("ef" * 32).exists()
    # Named like a store's partial directory, by a pid above Linux's pid_max (never alive).
    partial = cache.directory / "12" / f".{'12' * 32}.999999999.x1y2"
    (partial / "files").mkdir(parents=True)
    (partial / "files" / "best_model.zip").write_bytes(b"half")
    removed, freed = cache.prune(older_than_days=0)
    assert removed == 1 and freed == 4 and not partial.exists()


def test_a_corrupt_input_from_the_cache_takes_its_entry_with_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    cache = OutputCache(tmp_path / "cache")
    monkeypatch.setenv(CACHE_ENV, str(cache.directory))
    outputs, names = _outputs(tmp_path)
    cache.store("aa" * 32, outputs, names, "evaluate_expert")
    error = quarantine(outputs["scores"], "not a table", "evaluate_expert")
    assert str(outputs["scores"]) in str(error) and "aa" * 32 in str(error)
    assert not cache.entry("aa" * 32).exists() and not outputs["scores"].exists()
    assert (outputs["scores"].parent / "scores.csv.corrupt").exists()


class _Files(list):
    """Snakemake's named file lists: iterate the paths, ``items()`` by name."""

    def __init__(self, **named: str) -> None:
        super().__init__(named.values())
        self._named = named

    def items(self):
        return self._named.items()


def test_an_unreadable_input_is_named_with_the_fix(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Root reads a chmod 000 file, so the refusal is simulated where the key hashes it."""
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "cache"))
    demo = tmp_path / "results" / "demos" / "cube.h5"
    demo.parent.mkdir(parents=True)
    demo.write_bytes(b"x")

    def refuse(path):
        raise PermissionError(13, "Permission denied", str(path))

    monkeypatch.setattr(cpd.store.cache, "sha256_file", refuse)
    job = SimpleNamespace(
        rule="distill_replay",
        wildcards=_Files(run="0"),
        params=_Files(lr=1.0),
        input=_Files(demos=str(demo)),
        output=_Files(scores=str(tmp_path / "results" / "scores.csv")),
        config={"results_dir": str(tmp_path / "results")},
    )
    with pytest.raises(UnreadableInputError) as error:
        run_cached(job, lambda: None)
    assert f"{demo}: an input of distill_replay is not readable" in str(error.value)
    assert "chmod u+r" in str(error.value)


# ---- Drills on the real workflow (smoke config, a cache in a temporary directory) ----

EXPERT_SCORES = f"{SMOKE_RESULTS}/experts/cube/scores.csv"
GAIT = f"{SMOKE_RESULTS}/experts/cube/seed0/gait.json"


def _restored(directory: Path) -> int:
    return sum("restored" in p.read_text() for p in (directory / "logs").rglob("*.log"))


def build(directory: Path, target: str, cache: Path | str, *configs: str, env=None):
    args = [arg for c in (SMOKE, *configs) for arg in ("--configfile", c)]
    result = snakemake(directory, "-j2", target, *args, timeout=1500, cache=cache, env=env)
    assert result.returncode == 0, result.stdout[-4000:]
    return result


def entry_of(cache: Path, reference: Path, output: str) -> Path:
    """The cache entry the reference tree stored its ``output`` (relative to results_dir) in.

    Equal bytes may sit in several entries (other tests' keys), so the entry is the one
    the reference tree's own logs name."""
    digest = hashlib.sha256((reference / SMOKE_RESULTS / output).read_bytes()).hexdigest()
    named = {
        Path(line.rsplit(" ", 1)[-1]).name
        for log in (reference / "logs").rglob("*.log")
        for line in log.read_text().splitlines()
        if "as cache entry " in line
    }
    found = [
        marker.parent
        for marker in cache.glob("*/*/entry.json")
        if marker.parent.name in named
        and any(
            f["path"] == output and f["sha256"] == digest
            for f in json.loads(marker.read_text())["files"].values()
        )
    ]
    assert len(found) == 1, found
    return found[0]


@pytest.fixture
def cached(smoke_tree: Path, smoke_cache: Path) -> tuple[Path, Path]:
    """(the finished smoke tree, computed into a fresh cache; that cache). Drills only add
    entries to that cache; one that damages or replaces an entry takes a ``private`` copy,
    so drills may run beside each other (pytest-xdist) and read the same entries."""
    assert _restored(smoke_tree) == 0
    return smoke_tree, smoke_cache


def fresh(tmp_path: Path, name: str = "tree") -> Path:
    """A new checkout of the workflow, without results."""
    (tmp_path / name).mkdir()
    return copy_workflow(tmp_path / name)


def private(cache: Path, tmp_path: Path) -> Path:
    """A copy of the shared cache for a drill that damages or replaces entries, so the
    shared one stays as the reference tree made it for the other drills. Entries being
    written beside it (dot-named until one rename publishes them) are left out."""
    copy = tmp_path / "private-cache"
    return Path(shutil.copytree(cache, copy, ignore=shutil.ignore_patterns(".*")))


def same_file(a: Path, b: Path, name: str) -> bool:
    return (a / name).read_bytes() == (b / name).read_bytes()


@pytest.mark.slow
def test_config_a_then_b_then_a_restores_from_the_cache(cached, tmp_path: Path) -> None:
    reference, cache = cached
    directory = fresh(tmp_path)
    config_b = yaml.safe_load((directory / SMOKE).read_text())
    config_b["distill"]["lr"] = 0.5
    (directory / "b.yaml").write_text(yaml.safe_dump(config_b))
    first = build(directory, TABLE, cache)
    assert same_file(directory, reference, TABLE)
    # One console line per restored job: rule, wildcards, entry.
    assert "cpd cache: train_expert object=cube seed=0: restored 6 outputs from" in first.stdout
    build(directory, TABLE, cache, "b.yaml")
    assert not same_file(directory, reference, TABLE)
    start = time.monotonic()
    build(directory, TABLE, cache)
    print(json.dumps({"A_again_s": round(time.monotonic() - start, 1)}))
    assert same_file(directory, reference, TABLE)


@pytest.mark.slow
def test_a_second_results_tree_restores_every_job_from_one_cache(cached, tmp_path: Path) -> None:
    """Keys and provenance hold no places: an overlay that only renames ``results_dir``
    restores every cacheable job of the table from the reference tree's entries (none is
    computed and stored anew), and its table has the same bytes."""
    reference, cache = cached
    directory = fresh(tmp_path)
    elsewhere = yaml.safe_load((directory / SMOKE).read_text())  # the last --configfile wins
    elsewhere.update(results_dir="results-elsewhere", logs_dir="logs/elsewhere")
    (directory / "elsewhere.yaml").write_text(yaml.safe_dump(elsewhere))
    build(directory, "results-elsewhere/tables/cpd_M100.csv", cache, "elsewhere.yaml")
    logs = [log.read_text() for log in (directory / "logs").rglob("*.log")]
    computed = [text.splitlines()[0] for text in logs if "as cache entry" in text]
    assert computed == [] and _restored(directory) >= 10, computed
    assert (directory / "results-elsewhere/tables/cpd_M100.csv").read_bytes() == (
        reference / TABLE
    ).read_bytes()


@pytest.mark.slow
def test_an_altered_entry_is_set_aside_and_recomputed(cached, tmp_path: Path) -> None:
    reference, shared = cached
    cache = private(shared, tmp_path)
    scores = "cpd/ReplayBR/M100/kl/run0/scores.csv"
    entry = entry_of(cache, reference, scores)
    stored = entry / "files" / scores
    stored.write_text(stored.read_text().replace("-", "+", 1))  # one character
    directory = fresh(tmp_path)
    result = build(directory, TABLE, cache)
    assert same_file(directory, reference, TABLE)
    # One line on the console names the job, the key, why and where the entry went.
    assert re.search(
        rf"cpd cache: distill_replay .*run=0.*: refused cache entry {entry.name} \(.*sha256 "
        r"differs.*\); moved to \S+/corrupt/",
        result.stdout,
    ), result.stdout[-3000:]
    log = (directory / "logs/smoke/distill/ReplayBR/M100/kl/run0.log").read_text()
    assert f"cache entry {entry}: {stored}: sha256 differs" in log and "moved to" in log
    assert (
        "stored" in log
        and (entry / "files" / scores).read_bytes()
        == (reference / SMOKE_RESULTS / scores).read_bytes()
    )  # the fresh outputs replaced the entry


@pytest.mark.slow
def test_swapped_outputs_are_restored_by_name(cached, tmp_path: Path) -> None:
    reference, cache = cached
    directory = fresh(tmp_path)
    common = directory / "workflow/rules/common.smk"
    text = common.read_text()
    swapped = text.replace(
        '    "scores": result("experts/{object}/scores.csv"),\n'
        '    "meta": result("experts/{object}/scores.json"),\n',
        '    "meta": result("experts/{object}/scores.json"),\n'
        '    "scores": result("experts/{object}/scores.csv"),\n',
    )
    assert swapped != text
    common.write_text(swapped)
    result = build(directory, TABLE, cache)
    assert "evaluate_expert object=cube: restored" in result.stdout
    assert same_file(directory, reference, EXPERT_SCORES)
    assert same_file(directory, reference, TABLE)


def _package_copy(tmp_path: Path) -> Path:
    """A copy of the cpd package that PYTHONPATH puts before the installed one."""
    site = tmp_path / "site"
    shutil.copytree(REPO / "cpd", site / "cpd", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(REPO / "workflow" / "schemas", site / "workflow" / "schemas")  # cpd.config's
    return site


@pytest.mark.slow
def test_a_changed_module_that_no_list_names_misses(cached, tmp_path: Path) -> None:
    """An edit to a module that only the expert evaluation imports (no list names it)
    misses that job's entry and no other: the gaits, experts and selection restore."""
    reference, cache = cached
    site = _package_copy(tmp_path)
    scores = site / "cpd" / "experts" / "scores.py"
    text = scores.read_text()
    changed = text.replace(
        '"score": format_score(stats.scores[k]),', '"score": format_score(stats.scores[k] + 1),'
    )
    assert changed != text
    scores.write_text(changed)
    env = {"PYTHONPATH": str(site)}
    directory = fresh(tmp_path)
    build(directory, EXPERT_SCORES, cache, env=env)
    assert _restored(directory) == 5  # two gaits, two experts, the selection
    evaluation = (directory / "logs/smoke/evaluate_expert/cube.log").read_text()
    assert "restored" not in evaluation and "as cache entry" in evaluation
    assert not same_file(directory, reference, EXPERT_SCORES)  # the edit moved the scores
    # Computed without the cache from the same upstream files, the same bytes.
    made = (directory / EXPERT_SCORES).read_bytes()
    again = snakemake(
        directory,
        "-j1",
        EXPERT_SCORES,
        "--forcerun",
        "evaluate_expert",
        "--configfile",
        SMOKE,
        env=env,
        timeout=600,
    )
    assert again.returncode == 0, again.stdout[-4000:]
    assert (directory / EXPERT_SCORES).read_bytes() == made
    # A finished tree reruns it too, and only it: the rule's code hash is a param.
    dry = snakemake(reference, "-n", EXPERT_SCORES, "--configfile", SMOKE, env=env)
    assert "evaluate_expert" in dry.stdout and "Nothing to be done" not in dry.stdout
    assert "train_expert" not in dry.stdout and "search_gait" not in dry.stdout


@pytest.mark.slow
def test_a_changed_package_version_misses(cached, tmp_path: Path) -> None:
    reference, cache = cached
    site = tmp_path / "site"
    (site / "h5py-0.0.0.dist-info").mkdir(parents=True)
    (site / "h5py-0.0.0.dist-info" / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: h5py\nVersion: 0.0.0\n"
    )
    directory = fresh(tmp_path)
    build(directory, GAIT, cache, env={"PYTHONPATH": str(site)})
    assert _restored(directory) == 0
    gait, before = (json.loads((d / GAIT).read_text()) for d in (directory, reference))
    assert gait["gait"] == before["gait"]  # computed again, to the same gait
    assert gait["provenance"]["versions"]["h5py"] == "0.0.0"


@pytest.mark.slow
def test_a_truncated_cached_model_is_a_miss(cached, tmp_path: Path) -> None:
    reference, shared = cached
    cache = private(shared, tmp_path)
    model = "experts/cube/seed0/best_model.zip"
    stored = entry_of(cache, reference, model) / "files" / model
    stored.write_bytes(stored.read_bytes()[:1000])
    directory = fresh(tmp_path)
    build(directory, EXPERT_SCORES, cache)
    assert same_file(directory, reference, EXPERT_SCORES)
    assert "sha256 differs" in (directory / "logs/smoke/train_expert/cube/seed0.log").read_text()
    # The recomputed expert has the same bytes, so every other job restores: no cascade.
    # two gaits, seed 1, the selection and the evaluation.
    assert _restored(directory) == 5


@pytest.mark.slow
def test_a_model_stored_corrupt_is_named_with_its_entry_then_rebuilt(
    cached, tmp_path: Path
) -> None:
    """Bytes that were bad when stored pass the entry's own check: the consumer's checked
    read finds them, names file and entry, and sets both aside."""
    reference, shared = cached
    cache = private(shared, tmp_path)
    selection = reference / SMOKE_RESULTS / "experts/cube/selected.json"
    model = f"experts/cube/seed{json.loads(selection.read_text())['seed']}/top_models.zip"
    entry = entry_of(cache, reference, model)
    record = json.loads((entry / "entry.json").read_text())
    stored = entry / "files" / model
    stored.write_bytes(b"\0" * 100)
    name = next(n for n, f in record["files"].items() if f["path"] == model)
    record["files"][name]["sha256"] = hashlib.sha256(stored.read_bytes()).hexdigest()
    (entry / "entry.json").write_text(json.dumps(record))
    directory = fresh(tmp_path)
    failed = snakemake(directory, "-j2", EXPERT_SCORES, "--configfile", SMOKE, cache=cache)
    assert failed.returncode != 0
    log = (directory / "logs/smoke/select_expert/cube.log").read_text()
    path = f"{SMOKE_RESULTS}/{model}"
    assert f"{path}: not a readable model" in log and f"cache entry {entry.name}" in log
    assert not entry.exists() and (directory / f"{path}.corrupt").exists()
    build(directory, EXPERT_SCORES, cache)
    assert same_file(directory, reference, EXPERT_SCORES)
