"""Strategies from files outside the package, named by the config's ``strategy_modules``.

A researcher writes one file that subclasses a strategy and decorates it with
:func:`cpd.distill.strategies.register_strategy` (docs/extending.md), lists the file under
``strategy_modules`` and the strategy's name under ``strategies``. The Snakefile's config
check loads the files and records their absolute paths in ``$CPD_STRATEGY_MODULES``, which
every job inherits, so a job's registry (``cpd.distill.strategies`` loads them when it is
imported) holds the same strategies as the workflow's.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path

MODULES_ENV = "CPD_STRATEGY_MODULES"


def module_name(path: Path) -> str:
    """The name a strategy file is imported under: one per file, whatever its stem."""
    return f"cpd_strategy_{hashlib.sha256(str(path).encode()).hexdigest()[:12]}_{path.stem}"


def load_strategy_modules(paths: Iterable[str | os.PathLike[str]]) -> list[str]:
    """Import each strategy file once (its strategies register themselves); the names added."""
    from cpd.distill.strategies import STRATEGIES

    before = set(STRATEGIES)
    for given in paths:
        path = Path(given).resolve()
        name = module_name(path)
        if name in sys.modules:
            continue
        if not path.is_file():
            raise FileNotFoundError(f"strategy module {given}: no such file")
        spec = importlib.util.spec_from_file_location(name, path)
        if spec is None or spec.loader is None:
            raise ImportError(f"strategy module {given}: not a Python file")
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        try:
            spec.loader.exec_module(module)
        except BaseException:
            del sys.modules[name]
            raise
    return [name for name in STRATEGIES if name not in before]


def use_strategy_modules(paths: Sequence[str | os.PathLike[str]]) -> list[str]:
    """Load ``paths`` here and name them in ``$CPD_STRATEGY_MODULES`` for every job started
    from this process; the strategy names they added."""
    absolute = [str(Path(p).resolve()) for p in paths]
    added = load_strategy_modules(absolute)
    if absolute:
        os.environ[MODULES_ENV] = os.pathsep.join(absolute)
    else:
        os.environ.pop(MODULES_ENV, None)
    return added


def modules_from_environment() -> list[str]:
    """The strategy files ``$CPD_STRATEGY_MODULES`` names (none if unset)."""
    value = os.environ.get(MODULES_ENV, "")
    return [p for p in value.split(os.pathsep) if p]


def strategy_file_hash(name: str) -> str:
    """The sha256 of the file that defines strategy ``name`` when it lies outside the package
    (a rule param: editing it reruns that strategy's runs); "" for the package's own, which
    the rules' code hashes cover."""
    import inspect

    import cpd
    from cpd.distill.strategies import STRATEGIES

    source = Path(inspect.getfile(STRATEGIES[name])).resolve()
    if source.is_relative_to(Path(cpd.__file__).resolve().parent):
        return ""
    return hashlib.sha256(source.read_bytes()).hexdigest()
