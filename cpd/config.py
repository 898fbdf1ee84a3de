"""The workflow configuration: validation against the schema, and typed sections.

The JSON schema in ``workflow/schemas/config.schema.yaml`` is the single source
of keys, defaults and allowed names; Snakemake validates ``config`` with it and
:func:`load_config` does the same from Python. The dataclasses below are what
the code reads, and they add the checks a schema cannot express (e.g. that the
PPO budget is a whole number of rollouts). They have no defaults of their own:
defaults live in the schema only, so build them from a validated config.
"""

from __future__ import annotations

import copy
import difflib
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Self

import jsonschema
import yaml

REFERENCE_TIME_STEP = 0.0004
PAPER_TIME_STEP = 0.0002
"""The substep the paper trained at (``paper.yaml``); the authors' code defaults to 0.0004 s."""
"""The authors' PyBullet substep (seconds): with the default solver, the reference physics."""

SCHEMA_PATH = Path(__file__).resolve().parents[1] / "workflow" / "schemas" / "config.schema.yaml"


class ConfigError(ValueError):
    """A configuration that the workflow would reject; the message names the key and value."""


def load_schema(path: Path = SCHEMA_PATH) -> dict[str, Any]:
    """The config JSON schema (YAML)."""
    if not path.is_file():
        raise ConfigError(f"config schema not found at {path}; run from a checkout of the repo")
    with open(path) as handle:
        return yaml.safe_load(handle)


def _is_integer(checker: Any, instance: Any) -> bool:
    """A whole number written as one: ``1.0`` and ``True`` are not integers here."""
    return isinstance(instance, int) and not isinstance(instance, bool)


def _is_number(checker: Any, instance: Any) -> bool:
    return isinstance(instance, int | float) and not isinstance(instance, bool)


def _with_defaults(validator_class: type) -> type:
    """A validator class that fills in ``default`` values while validating, as Snakemake does.

    Its integers are strict: JSON Schema counts ``1.0`` as an integer, but a
    float where a count belongs reruns jobs or crashes them later (``M100.0``).
    """
    validate_properties = validator_class.VALIDATORS["properties"]
    type_checker = validator_class.TYPE_CHECKER.redefine_many(
        {"integer": _is_integer, "number": _is_number}
    )

    def set_defaults(validator, properties, instance, schema) -> Iterator:
        if isinstance(instance, dict):
            for name, subschema in properties.items():
                if "default" in subschema:
                    instance.setdefault(name, copy.deepcopy(subschema["default"]))
        yield from validate_properties(validator, properties, instance, schema)

    return jsonschema.validators.extend(
        validator_class, {"properties": set_defaults}, type_checker=type_checker
    )


def _describe(error: jsonschema.ValidationError) -> str:
    where = ".".join(str(part) for part in error.absolute_path) or "<top level>"
    message = error.message
    if error.validator == "additionalProperties" and isinstance(error.instance, dict):
        known = list(error.schema.get("properties", {}))
        hints = [
            f"{key!r}: did you mean {close[0]!r}?"
            for key in error.instance
            if key not in known and (close := difflib.get_close_matches(str(key), known, 1))
        ]
        valid = f" (valid keys: {', '.join(known)})" if known else ""
        message = "; ".join([message + valid, *hints])
    return f"{where}: {message}"


def _check_strategies(config: Mapping[str, Any], source: str) -> None:
    """Every configured strategy is in the registry, with the config's own strategy files."""
    from cpd.distill.plugins import load_strategy_modules
    from cpd.distill.strategies import STRATEGIES

    try:
        load_strategy_modules(config["strategy_modules"])
    except (OSError, ImportError, ValueError, TypeError) as error:
        raise ConfigError(f"invalid {source}:\n  strategy_modules: {error}") from None
    valid = [name for name in STRATEGIES if name != "Joint"]
    for index, name in enumerate(config["strategies"]):
        if name not in valid:
            raise ConfigError(
                f"invalid {source}:\n  strategies.{index}: {name!r} is not one of {valid}"
                " (a strategy of your own: strategy_modules, docs/extending.md)"
            )


def validate_config(data: Mapping[str, Any], source: str = "config") -> dict[str, Any]:
    """A validated deep copy of ``data`` with schema defaults filled in.

    Raises :class:`ConfigError` listing every violation as ``key.path: message``.
    """
    schema = load_schema()
    validator = _with_defaults(jsonschema.Draft202012Validator)(schema)
    config = copy.deepcopy(dict(data))
    errors = sorted(validator.iter_errors(config), key=lambda e: list(map(str, e.absolute_path)))
    if errors:
        details = "\n  ".join(_describe(error) for error in errors)
        raise ConfigError(f"invalid {source}:\n  {details}")
    Config.from_dict(config)
    _check_strategies(config, source)
    for name in config.get("expert_overrides", {}):
        if name not in config["objects"]:
            raise ConfigError(
                f"invalid {source}:\n  expert_overrides.{name}: not one of objects "
                f"{config['objects']}"
            )
        recipe = expert_recipe(config, name)
        errors = sorted(
            validator.iter_errors(recipe), key=lambda e: list(map(str, e.absolute_path))
        )
        if errors:
            details = "\n  ".join(_describe(error) for error in errors)
            raise ConfigError(f"invalid {source}, expert_overrides.{name} merged:\n  {details}")
        try:
            Config.from_dict(recipe)
        except ConfigError as error:
            raise ConfigError(f"{source}, expert_overrides.{name}: {error}") from None
    return config


def recipe_label(recipe: Mapping[str, Any]) -> str:
    """An expert recipe in words, for the experts table: method, budget, training physics."""
    steps = recipe["ppo"]["total_timesteps"]
    if recipe["expert_method"] == "gait_residual":
        gait = recipe["gait"]
        label = (
            f"gait {gait['period']} steps ({gait['generations']} x {gait['popsize']} CMA-ES)"
            f" + PPO residual {steps:,} steps"
        )
    else:
        label = f"PPO {steps:,} steps"
    return f"{label}, substep {recipe['physics']['bullet_time_step']:g} s"


EXPERT_SECTIONS = ("gait", "ppo", "physics")
"""The sections an object's expert recipe may override (beside ``expert_method``)."""


def expert_recipe(config: Mapping[str, Any], object_name: str) -> dict[str, Any]:
    """The config an object's experts train with: ``expert_overrides[object_name]`` merged
    over ``config`` (a validated config; the result has no overrides of its own)."""
    override = config.get("expert_overrides", {}).get(object_name, {})
    recipe = copy.deepcopy({k: v for k, v in config.items() if k != "expert_overrides"})
    if "expert_method" in override:
        recipe["expert_method"] = override["expert_method"]
    for section in EXPERT_SECTIONS:
        _merge(recipe[section], override.get(section, {}))
    return recipe


class _StrictLoader(yaml.SafeLoader):
    """YAML that refuses a key written twice in one mapping (PyYAML keeps the last)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: dict[Any, yaml.Mark] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None,
                    None,
                    f"duplicate key {key!r} (first at line {seen[key].line + 1})",
                    key_node.start_mark,
                )
            seen[key] = key_node.start_mark
        return super().construct_mapping(node, deep=deep)


def read_yaml(path: str | Path) -> Any:
    """Parse a YAML file strictly; errors name the file, line and column."""
    path = Path(path)
    try:
        with open(path) as handle:
            return yaml.load(handle, Loader=_StrictLoader)
    except yaml.MarkedYAMLError as error:
        mark = error.problem_mark
        where = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark else str(path)
        raise ConfigError(f"{where}: {error.problem or error}") from None
    except yaml.YAMLError as error:
        raise ConfigError(f"{path}: {error}") from None


PAPER_DEMO_EPISODES = 1000
"""Episodes per demonstration in the paper: its M = 10 / 100 / 1000 are 1% / 10% / 100%."""


def scale_name(results_dir: str) -> str:
    """The scale a config makes, named by its results tree: ``results`` is the default
    scale's, ``results-NAME`` scale NAME's (``results-smoke``: smoke), else the tree's name.

    Read from the config's content, not its file names, so the same settings under
    another file name (or with keys reordered) label, and rerun, nothing new.
    """
    name = Path(results_dir).name
    return "default" if name == "results" else name.removeprefix("results-")


def is_dry_run(arguments: Sequence[str]) -> bool:
    """Whether this Snakemake command line is a dry run (``-n``, ``--dry-run``, ``-np``, ...),
    read with Snakemake's own parser: the Snakefile is parsed before Snakemake says."""
    from snakemake.cli import get_argument_parser

    known, _ = get_argument_parser().parse_known_args(list(arguments))
    return bool(known.dryrun)


def misplaced_target(
    arguments: Iterable[str], results_dir: str, configfiles: Sequence[str]
) -> str | None:
    """Why a requested ``results*/...`` path cannot be built with these config files, or None.

    Each scale writes its own tree, so ``results-smoke/...`` needs the smoke config;
    without this the user only hears that no rule produces the file.
    """
    shipped = SCHEMA_PATH.parents[1] / "configs"
    for target in arguments:
        root = target.split("/", 1)[0]
        if not root.startswith("results") or "/" not in target or root == results_dir:
            continue
        scale = root.removeprefix("results-")
        if root == "results":
            fix = "results/ is the default scale's (config.yaml alone): drop the --configfile"
        elif (shipped / f"{scale}.yaml").is_file():
            config = f"workflow/configs/{scale}.yaml"
            fix = f"its config is {config}: put --configfile {config} after the targets"
        else:
            fix = f"ask for {results_dir}/..., or add the config whose results_dir is {root}"
        return (
            f"{target} is outside this config's results_dir {results_dir!r} "
            f"({' + '.join(configfiles)}); {fix}."
        )
    return None


def check_config_files(paths: Iterable[str | Path]) -> None:
    """Parse every config file strictly (duplicate keys, syntax) before Snakemake uses them.

    Snakemake's own loader keeps the last of two equal keys without a word.
    """
    for path in paths:
        if Path(path).is_file():
            data = read_yaml(path)
            if not isinstance(data, dict):
                # Snakemake refuses these too, with a message that names no file.
                got = "nothing (an empty file)" if data is None else f"a {type(data).__name__}"
                raise ConfigError(
                    f"{path}: expected a mapping of sections (key: value), got {got}; "
                    "Snakemake refuses a config file without keys at top level"
                )


def check_config(paths: Sequence[str | Path]) -> dict[str, Any]:
    """Check config files as the workflow merges them (``config.yaml``, then overlays).

    Each file is parsed strictly (errors name file, line and column), then the
    merged config is validated; returns it. ``cpd check-config`` runs this:
    Snakemake reads ``--configfile`` overlays before any workflow code runs, and
    its own message for a broken one names no file.
    """
    merged: dict[str, Any] = {}
    for path in paths:
        if not Path(path).is_file():
            raise ConfigError(f"{path}: no such config file")
        check_config_files([path])
        _merge(merged, read_yaml(path) or {})
    return validate_config(merged, source=" + ".join(map(str, paths)))


def _merge(base: dict[str, Any], overlay: Mapping[str, Any]) -> None:
    """Snakemake's ``--configfile`` update: nested mappings merge, other values replace."""
    for key, value in overlay.items():
        if isinstance(value, Mapping) and isinstance(base.get(key), dict):
            _merge(base[key], value)
        else:
            base[key] = copy.deepcopy(value)


def load_config(path: str | Path) -> dict[str, Any]:
    """Read a YAML config file and validate it (see :func:`validate_config`)."""
    path = Path(path)
    data = read_yaml(path) or {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of sections, got {type(data).__name__}")
    return validate_config(data, source=str(path))


class _Section:
    """Construction of a config dataclass from its (validated) mapping."""

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Self:
        names = {f.name for f in fields(cls)}  # type: ignore[arg-type]
        unknown, missing = sorted(set(data) - names), sorted(names - set(data))
        if unknown or missing:
            raise ConfigError(
                f"{cls.__name__}: unknown keys {unknown}, missing keys {missing};"
                " build sections from a config that validate_config accepted"
            )
        return cls(**data)


@dataclass(frozen=True)
class PhysicsConfig(_Section):
    """Simulator settings; the same for training, demonstrations and evaluation."""

    bullet_time_step: float  # seconds per PyBullet substep
    init_noise: float
    reward: str
    solver_iterations: int | None  # None: PyBullet's default
    reset_mode: str  # "settle" (the authors' reset) or "snapshot"
    gait_clock: tuple[int, ...]  # periods (env steps) whose phase the observation carries

    def __post_init__(self) -> None:
        object.__setattr__(self, "gait_clock", tuple(self.gait_clock))

    def reference(self) -> PhysicsConfig:
        """The authors' physics with this config's noise and reward: substep 0.0004 s,
        PyBullet's 50 solver iterations, the settling reset.

        Experts are also scored here, so a score earned by exploiting a faster
        preset shows as a gap between the two.
        """
        return replace(
            self, bullet_time_step=REFERENCE_TIME_STEP, solver_iterations=None, reset_mode="settle"
        )

    def paper_physics(self) -> PhysicsConfig:
        """The reference physics at the paper's substep, 0.0002 s: what its experts met."""
        return replace(self.reference(), bullet_time_step=PAPER_TIME_STEP)

    def env_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of ``gymnasium.make("cpd/InHandRotation-v0", ...)``."""
        return {
            "bullet_time_step": self.bullet_time_step,
            "init_noise": self.init_noise,
            "reward": self.reward,
            "solver_iterations": self.solver_iterations,
            "reset_mode": self.reset_mode,
            "gait_periods": self.gait_clock,
        }


@dataclass(frozen=True)
class PPOConfig(_Section):
    """PPO hyper-parameters and the evaluation schedule of expert training.

    Step counts are environment steps summed over the ``n_envs`` environments.
    """

    total_timesteps: int
    n_envs: int
    n_steps: int
    batch_size: int
    n_epochs: int
    learning_rate: float
    gamma: float
    gae_lambda: float
    clip_range: float
    ent_coef: float
    vf_coef: float
    max_grad_norm: float
    log_std_init: float
    reward_scale: float  # training reward multiplier; evaluations report unscaled returns
    eval_every: int
    eval_episodes: int

    @property
    def rollout_steps(self) -> int:
        """Environment steps per PPO update (``n_steps`` in each of ``n_envs`` envs)."""
        return self.n_steps * self.n_envs

    def __post_init__(self) -> None:
        # PPO only stops and evaluates between rollouts, so budgets that are not
        # whole rollouts would silently overshoot; say so instead.
        rollout = self.rollout_steps
        for name in ("total_timesteps", "eval_every"):
            value = getattr(self, name)
            if value % rollout:
                raise ConfigError(
                    f"ppo.{name} = {value} is not a multiple of ppo.n_steps * ppo.n_envs"
                    f" = {rollout}; use e.g. {max(rollout, value - value % rollout)}"
                )
        if self.batch_size > rollout:
            raise ConfigError(
                f"ppo.batch_size = {self.batch_size} exceeds the rollout of {rollout} steps"
            )


@dataclass(frozen=True)
class GaitConfig(_Section):
    """The CMA-ES gait primitive of ``expert_method: gait_residual`` and its residual's bound."""

    period: int  # env steps
    harmonics: int
    popsize: int
    generations: int
    starts: int  # perturbed starts per candidate
    sigma: float
    objective: str  # "upright_score" or "score"
    check_every: int  # generations
    check_episodes: int
    residual_scale: float

    @property
    def n_params(self) -> int:
        """Fourier coefficients: an offset and a cos/sin pair per harmonic, per torque."""
        return 8 * (2 * self.harmonics + 1)


@dataclass(frozen=True)
class DemosConfig(_Section):
    """How many stochastic expert episodes each demonstration holds."""

    episodes: int
    seed: int


@dataclass(frozen=True)
class RecordConfig(_Section):
    """Seed of the recorded rollouts."""

    seed: int


@dataclass(frozen=True)
class DistillConfig(_Section):
    """Supervised training of the student on one experience."""

    epochs: int
    batch_size: int  # transitions
    optimizer: str
    lr: float
    loss: str
    priority: str


@dataclass(frozen=True)
class SelectionConfig(_Section):
    """Choosing each object's expert: re-scoring the best checkpoints on fresh starts."""

    top_k: int  # checkpoints per seed, by training evaluation
    episodes: int  # selection episodes per checkpoint


@dataclass(frozen=True)
class EvalConfig(_Section):
    """Deterministic evaluation of students and experts on every object."""

    episodes: int
    seed: int


@dataclass(frozen=True)
class Config:
    """The whole validated configuration."""

    results_dir: str
    logs_dir: str
    objects: tuple[str, ...]
    expert_seeds: tuple[int, ...]
    expert_method: str  # "ppo" or "gait_residual"
    gait: GaitConfig
    physics: PhysicsConfig
    ppo: PPOConfig
    demos: DemosConfig
    record: RecordConfig
    distill: DistillConfig
    strategies: tuple[str, ...]
    strategy_modules: tuple[str, ...]  # files registering strategies of their own
    memory_sizes: tuple[int, ...]  # episodes of the paper's 1000-episode demonstration
    losses: tuple[str, ...]
    unseen_objects: tuple[str, ...]
    runs: int
    eval: EvalConfig
    selection: SelectionConfig
    expert_overrides: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Config:
        """Typed view of a config that :func:`validate_config` accepted."""
        return cls(
            results_dir=data["results_dir"],
            logs_dir=data["logs_dir"],
            objects=tuple(data["objects"]),
            expert_seeds=tuple(data["expert_seeds"]),
            expert_method=data["expert_method"],
            gait=GaitConfig.from_dict(data["gait"]),
            physics=PhysicsConfig.from_dict(data["physics"]),
            ppo=PPOConfig.from_dict(data["ppo"]),
            demos=DemosConfig.from_dict(data["demos"]),
            record=RecordConfig.from_dict(data["record"]),
            distill=DistillConfig.from_dict(data["distill"]),
            strategies=tuple(data["strategies"]),
            strategy_modules=tuple(data["strategy_modules"]),
            memory_sizes=tuple(data["memory_sizes"]),
            losses=tuple(data["losses"]),
            unseen_objects=tuple(data["unseen_objects"]),
            runs=int(data["runs"]),
            eval=EvalConfig.from_dict(data["eval"]),
            selection=SelectionConfig.from_dict(data["selection"]),
            expert_overrides=copy.deepcopy(dict(data.get("expert_overrides", {}))),
        )

    def __post_init__(self) -> None:
        if (
            self.expert_method == "gait_residual"
            and self.gait.period not in self.physics.gait_clock
        ):
            raise ConfigError(
                f"expert_method gait_residual needs the gait's period ({self.gait.period}) in"
                f" physics.gait_clock (now {list(self.physics.gait_clock)}): the residual reads"
                f" the gait's phase from the observation; e.g. gait_clock: [{self.gait.period}]"
            )
