"""Code hashes derived from imports and rule text; the environment a result was made in."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from cpd.store.codehash import (
    PACKAGE_ROOT,
    code_files,
    environment,
    import_closure,
    rule_code,
    rule_text,
)

REPO = Path(__file__).resolve().parents[1]
WORKFLOW = REPO / "workflow"


@pytest.fixture
def tree(tmp_path: Path) -> tuple[Path, Path]:
    """A fake ``cpd`` package and workflow: two rules, one script importing a chain."""
    package = tmp_path / "cpd"
    (package / "sim").mkdir(parents=True)
    (package / "__init__.py").write_text("")
    (package / "sim" / "__init__.py").write_text("from cpd.sim.env import STEPS\n")
    (package / "sim" / "env.py").write_text("import numpy\nSTEPS = 100\nTABLE = 'table.csv'\n")
    (package / "experts.py").write_text("def f():\n    from cpd import sim\n")
    (package / "unused.py").write_text("X = 1\n")
    (package / "data").mkdir()
    (package / "data" / "table.csv").write_text("a\n1\n")
    (package / "data" / "other.csv").write_text("b\n1\n")  # no reachable module names it
    workflow = tmp_path / "workflow"
    (workflow / "rules").mkdir(parents=True)
    (workflow / "scripts").mkdir()
    (workflow / "scripts" / "train.py").write_text("from cpd.experts import f\n")
    (workflow / "rules" / "a.smk").write_text(
        "# a comment\n\n\nrule train:\n    params:\n        lr=1,\n\n"
        '    script:\n        "../scripts/train.py"\n\n\nrule other:\n    shell:\n        "true"\n'
    )
    return package, workflow


def test_closure_follows_lazy_and_from_imports_and_package_inits(tree) -> None:
    package, workflow = tree
    closure = import_closure(workflow / "scripts" / "train.py", package)
    names = [p.relative_to(package).as_posix() for p in closure if p.is_relative_to(package)]
    assert names == ["__init__.py", "experts.py", "sim/__init__.py", "sim/env.py"]


def test_rule_code_changes_with_any_reachable_module_only(tree) -> None:
    package, workflow = tree
    before = rule_code("train", workflow, package)
    (package / "unused.py").write_text("X = 2\n")
    assert rule_code("train", workflow, package) == before
    (package / "sim" / "env.py").write_text("import numpy\nSTEPS = 200\nTABLE = 'table.csv'\n")
    changed = rule_code("train", workflow, package)  # two hops away
    assert changed != before
    (package / "data" / "other.csv").write_text("b\n2\n")
    assert rule_code("train", workflow, package) == changed
    (package / "data" / "table.csv").write_text("a\n2\n")
    assert rule_code("train", workflow, package) != changed


def test_rule_code_is_the_same_wherever_the_workflow_lies(tree) -> None:
    """A copy of the workflow whose path sorts before the package's, or after it, hashes the
    same (the test suite's trees lie in /tmp, the package in the checkout)."""
    package, workflow = tree
    for name in ("a-copy", "z-copy"):
        copy = shutil.copytree(workflow, package.parent / name / "workflow")
        assert rule_code("train", copy, package) == rule_code("train", workflow, package), name


def test_an_import_that_only_checks_is_not_followed(tree) -> None:
    package, workflow = tree
    (package / "strategies.py").write_text("NAMES = ('Naive',)\n")
    (package / "experts.py").write_text(
        "def f():\n    from cpd import sim\n\n\n"
        "def check(name):\n    from cpd.strategies import NAMES  # code hash: checks only\n"
    )
    before = rule_code("train", workflow, package)
    (package / "strategies.py").write_text("NAMES = ('Naive', 'Cumulative')\n")
    assert rule_code("train", workflow, package) == before
    (package / "experts.py").write_text(
        "def f():\n    from cpd import sim\n\n\n"
        "def check(name):\n    from cpd.strategies import NAMES\n"
    )
    assert package / "strategies.py" in import_closure(workflow / "scripts" / "train.py", package)


def test_rule_code_covers_the_rule_text_but_not_other_rules(tree) -> None:
    package, workflow = tree
    smk = workflow / "rules" / "a.smk"
    before = rule_code("train", workflow, package)
    smk.write_text(smk.read_text().replace('"true"', '"false"'))
    assert rule_code("train", workflow, package) == before
    smk.write_text(smk.read_text().replace("lr=1", "lr=2"))
    assert rule_code("train", workflow, package) != before
    assert rule_text(workflow / "rules", "other").startswith("rule other:")
    with pytest.raises(ValueError, match="no rule 'missing'"):
        rule_code("missing", workflow, package)


def test_every_rule_hashes_its_own_code_and_reaches_config_py() -> None:
    """Each rule's ``code=`` param names the rule itself, and every script's closure
    includes the config package where the script uses the typed config."""
    for smk in (WORKFLOW / "rules").glob("*.smk"):
        for name, body in re.findall(r"^rule (\w+):\n((?:[ \t]+.*\n|\n)*)", smk.read_text(), re.M):
            if "script:" in body:
                assert f'code=code_of("{name}")' in body, f"{smk.name}: rule {name}"
    files = code_files("train_expert", WORKFLOW)
    relative = {
        p.relative_to(PACKAGE_ROOT).as_posix() for p in files if p.is_relative_to(PACKAGE_ROOT)
    }
    assert {
        "config/sections.py",
        "experts/train.py",
        "experts/residual.py",
        "sim/env.py",
    } <= relative
    assert not {"store/lineage.py", "data/job_minutes.csv", "results/data/paper_results.csv"} & (
        relative
    )
    # The config checks strategy names against the registry; no expert depends on them.
    assert not any(name.startswith("distill/") for name in relative), sorted(relative)
    assert PACKAGE_ROOT / "distill" / "strategies.py" in code_files("distill_first", WORKFLOW)
    paper = code_files("paper_comparison", WORKFLOW)
    assert PACKAGE_ROOT / "results" / "data" / "paper_results.csv" in paper


def test_environment_names_versions_machine_and_meshes() -> None:
    described = environment()
    assert described["packages"]["torch"].startswith("2.13.0")
    assert described["python"].startswith("3.11") and described["machine"]
    assert {"bunny.obj", "teddy2_VHACD_CHs.obj"} <= set(described["data"])
    assert all(len(digest) == 64 for digest in described["data"].values())
