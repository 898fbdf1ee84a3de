"""The documentation's commands work as printed, from the repository root, with no venv active.

Fast checks read README.md and docs/*.md: every fenced shell command calls the project's
programs as ``.venv/bin/...``, names scripts, configs and profiles that exist, and puts its
targets before ``--configfile``; relative links point at files and headings that exist.
The slow check dry-runs every command the README marks as smoke scale (a fenced block whose
first line is ``# smoke``, or any command with the smoke ``--configfile``) in a fresh clone.
"""

from __future__ import annotations

import itertools
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REPO, SMOKE, SMOKE_RESULTS

from cpd.store.cache import CACHE_ENV

README = REPO / "README.md"
PAGES = [README, *sorted((REPO / "docs").glob("*.md"))]
SHELL_LANGUAGES = {"bash", "sh", "shell"}
SMOKE_MARK = "# smoke"
VENV_BIN = ".venv/bin/"
# Programs that live in the venv: printed without .venv/bin/ they need an activated venv.
VENV_PROGRAMS = {"snakemake", "cpd", "python", "python3", "rerun", "pytest", "pip", "ruff"}
# Options whose value is a file or directory of the repository.
PATH_OPTIONS = {"--configfile", "--configfiles", "--profile", "--snakefile", "-s"}
REPO_PATH = re.compile(r"^(benchmarks|workflow|tests|\.ci)/|\.(py|yaml|yml|sh)$")
OPERATORS = re.compile(r"\s*(?:&&|\|\||\||;)\s*")
FENCE = re.compile(r"^[ \t]*```([^\n]*)\n(.*?)^[ \t]*```", re.M | re.S)  # also in list items
INLINE = re.compile(r"`([^`]+)`")
LINK = re.compile(r"\]\(([^)\s]+)\)")


def fenced_blocks(text: str) -> list[tuple[str, list[str]]]:
    """Each fenced block as (language, lines)."""
    return [(m[1].strip(), m[2].splitlines()) for m in FENCE.finditer(text)]


def block_commands(lines: list[str]) -> list[str]:
    """The commands of a shell block: continuation lines joined, comments and blanks dropped."""
    commands, pending = [], ""
    for line in lines:
        if line.rstrip().endswith("\\"):
            pending += line.rstrip()[:-1] + " "
            continue
        command = " ".join(shlex.split(pending + line, comments=True))
        pending = ""
        if command:
            commands.append(command)
    return commands


def shell_commands(text: str) -> list[tuple[bool, str]]:
    """(marked smoke, command) for every command of every fenced shell block."""
    found = []
    for language, lines in fenced_blocks(text):
        if language not in SHELL_LANGUAGES:
            continue
        marked = bool(lines) and lines[0].strip() == SMOKE_MARK
        found += [(marked, command) for command in block_commands(lines)]
    return found


def smoke_commands(text: str) -> list[str]:
    """The commands the README says to run at smoke scale."""
    return [c for marked, c in shell_commands(text) if marked or f"--configfile {SMOKE}" in c]


def simple_commands(command: str) -> list[list[str]]:
    """The words of each simple command in a pipeline or list, variable assignments dropped."""
    words = []
    for part in OPERATORS.split(command):
        argv = shlex.split(part)
        while argv and re.match(r"^[A-Za-z_][A-Za-z0-9_]*=", argv[0]):
            argv = argv[1:]
        argv = argv[: next((i for i, w in enumerate(argv) if w in (">", "<")), len(argv))]
        if argv:
            words.append(argv)
    return words


def problems(command: str) -> list[str]:
    """What would keep ``command`` from working as printed (empty: nothing found)."""
    found = []
    for argv in simple_commands(command):
        program = argv[0]
        if program in VENV_PROGRAMS:
            found.append(f"{program!r} needs an activated venv: print {VENV_BIN}{program}")
        elif program.startswith(VENV_BIN):
            if not (Path(sys.executable).parent / program.removeprefix(VENV_BIN)).exists():
                found.append(f"{program}: the venv has no such program")
        elif "/" in program and not (REPO / program).exists():
            found.append(f"{program}: no such file in the repository")
        after_configfile = False
        for previous, word in itertools.pairwise(argv):
            names_a_file = previous in PATH_OPTIONS or (
                REPO_PATH.search(word) and not word.startswith("-")
            )
            made_by_a_run = word.startswith(("results", "logs"))
            if names_a_file and not made_by_a_run and not (REPO / word).exists():
                shipped = sorted(REPO.glob(f"workflow/**/{word}"))
                if "/" in word or shipped:  # a bare name is the reader's own file, unless ours
                    hint = f" (did you mean {shipped[0].relative_to(REPO)}?)" if shipped else ""
                    found.append(f"{word}: no such file in the repository{hint}")
            if word in ("--configfile", "--configfiles"):
                after_configfile = True
            elif word.startswith("-"):
                after_configfile = False
            elif after_configfile and not word.endswith((".yaml", ".yml", ".json")):
                found.append(f"{word}: a target after --configfile is read as a config file")
    return found


def headings(page: Path) -> set[str]:
    """GitHub's anchors for the headings of ``page``."""
    text = FENCE.sub("", page.read_text())
    anchors = set()
    for title in re.findall(r"^#+ (.+)$", text, re.M):
        anchor = re.sub(r"[^\w\- ]", "", title.strip().lower().replace("`", ""))
        anchors.add(anchor.replace(" ", "-"))
    return anchors


def test_the_marked_smoke_commands_are_found() -> None:
    commands = smoke_commands(README.read_text())
    assert f"{VENV_BIN}snakemake -j2 {SMOKE_RESULTS}/tables/cpd_M100.csv --configfile {SMOKE}" in (
        commands
    )
    assert any(c.startswith(f"{VENV_BIN}rerun ") for c in commands)


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(REPO)))
def test_printed_commands_work_from_the_repository_root(page: Path) -> None:
    found = [f"{c!r}: {p}" for _, c in shell_commands(page.read_text()) for p in problems(c)]
    assert not found, "\n".join(found)


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(REPO)))
def test_inline_commands_are_printed_with_the_venv(page: Path) -> None:
    prose = FENCE.sub("", page.read_text())
    found = []
    for span in INLINE.findall(prose):
        command = " ".join(span.split())
        if "..." in command:  # a pattern, not a command
            continue
        if re.match(r"^(python3?|snakemake|pytest) ", command) or command.startswith(VENV_BIN):
            found += [f"{command!r}: {p}" for p in problems(command)]
    assert not found, "\n".join(found)


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(REPO)))
def test_relative_links_lead_somewhere(page: Path) -> None:
    found = []
    for target in LINK.findall(FENCE.sub("", page.read_text())):
        if re.match(r"^[a-z]+:", target):
            continue
        path, _, anchor = target.partition("#")
        linked = (page.parent / path).resolve() if path else page
        if not linked.exists():
            found.append(f"{target}: no such file")
        elif anchor and linked.suffix == ".md" and anchor not in headings(linked):
            found.append(f"{target}: no such heading in {linked.name}")
    assert not found, "\n".join(found)


@pytest.mark.parametrize(
    ("command", "problem"),
    [
        ("snakemake -j2 results/tables/cpd_M100.csv", "needs an activated venv"),
        ("python benchmarks/tumble_check.py --help", "needs an activated venv"),
        (".venv/bin/python benchmarks/no_such_script.py", "no such file"),
        (".venv/bin/snakemake -n --configfile workflow/configs/tiny.yaml", "no such file"),
        (".venv/bin/snakemake -n --configfile smoke.yaml", "did you mean workflow/configs/smoke"),
        (f".venv/bin/snakemake -n --configfile {SMOKE} results/x.csv", "a target after"),
    ],
)
def test_the_checker_catches_commands_that_do_not_work(command: str, problem: str) -> None:
    assert any(problem in p for p in problems(command)), problems(command)


def clone(destination: Path) -> Path:
    """A clone of the repository's HEAD with the working tree's changes on top, and the venv."""
    subprocess.run(
        ["git", "clone", "--quiet", "--shared", str(REPO), str(destination)],
        check=True,
        capture_output=True,
    )
    changed = subprocess.run(
        ["git", "ls-files", "--modified", "--others", "--exclude-standard", "-z"],
        cwd=REPO,
        check=True,
        capture_output=True,
        text=True,
    ).stdout.split("\0")
    for name in filter(None, changed):
        source, copy = REPO / name, destination / name
        if source.is_file():
            copy.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, copy)
        elif copy.is_file():
            copy.unlink()
    (destination / ".venv").symlink_to(Path(sys.executable).parent.parent)
    return destination


def dry_run(command: str) -> list[str]:
    """The dry run that checks ``command``: Snakemake's own ``-n``, or for another program a
    dry run of the smoke-scale results it opens (they must be targets the workflow makes)."""
    argv = shlex.split(command)
    if argv[0].endswith("/snakemake"):
        if "--unlock" in argv:
            return []
        if "--report" in argv:  # the report is of the default target: check that plans
            at = argv.index("--report")
            argv = argv[:at] + argv[at + 2 :]
        return argv if "-n" in argv else [argv[0], "-n", *argv[1:]]
    targets = [w for w in argv[1:] if w.startswith(f"{SMOKE_RESULTS}/") and not w.endswith("/")]
    return [f"{VENV_BIN}snakemake", "-n", *targets, "--configfile", SMOKE] if targets else []


def run_in(directory: Path, argv: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run(
        argv,
        cwd=directory,
        env={**os.environ, CACHE_ENV: "off"},
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        timeout=300,
        check=False,
    )


@pytest.mark.slow
def test_readme_smoke_commands_dry_run_in_a_fresh_clone(tmp_path: Path) -> None:
    fresh = clone(tmp_path / "clone")
    checked: set[tuple[str, ...]] = set()
    for command in smoke_commands(README.read_text()):
        argv = dry_run(command)
        plan = tuple(w for w in argv if not re.match(r"^-j\d*$", w))  # -j changes no plan
        if not argv or plan in checked:
            continue
        result = run_in(fresh, argv)
        checked_as = shlex.join(argv)
        assert result.returncode == 0, f"{command}\n(checked as {checked_as})\n{result.stdout}"
        checked.add(plan)
    assert len(checked) >= 2
    # The check fails on a wrong target: the smoke config's old header command.
    wrong = dry_run(f"{VENV_BIN}snakemake -j2 results/tables/cpd_M100.csv --configfile {SMOKE}")
    assert run_in(fresh, wrong).returncode != 0
