"""Experiment configs: a YAML or TOML file naming the grid an ``escagent sweep`` runs.

A config names the agents (each with its own ``make_agent`` options), the levels, the seeds and
the condition axes (models, prompts, encodings, world models, action interfaces)::

    name: thesis-single-shot
    levels: [lvl_1, lvl_3, lvl_5, lvl_9, lvl_11, lvl_12]
    repeats: 3                       # or seeds: [0, 1, 2]  or  seeds: {start: 0, count: 3}
    agents:
      - name: single-shot            # a registry name (escagent.agents.AGENTS) or "module:Factory"
        options: {max_tokens: 200}   # passed to make_agent unchanged
      - random                       # shorthand for {name: random}
    axes:
      models:                        # each sets the agent options backend / model / backend_options
        - label: llama3
          backend: ollama
          model: "llama3:70b"
          servers:                   # optional: episodes routed over several servers
            - http://gpu-a:11434     # (max_concurrency 1)
            - {url: "http://gpu-b:11434", max_concurrency: 4}
          price: {input_per_1k: 0.0005, output_per_1k: 0.0015}   # optional, for cost columns
      prompts: [base, cot]           # sets the option prompt
      encodings: [matrix, text]      # sets the option encoding
      world_models: [none, gold]     # sets the option nlwm
      actions: [skills, choices]     # sets the option actions (the action interface)

An axis multiplies only the agents it applies to: those whose factory takes the option(s) the axis
sets (found from the factory's signature), unless the agent lists ``axes`` itself, and unless the
agent fixes that option in its ``options`` (a fixed option wins). So ``random`` above runs once per
level and seed, ``single-shot`` once per level, seed, model, prompt, encoding and world model.

``curriculum: true`` runs the levels in the given order as one chain per agent, condition and seed
(carrying the agent's memory); string options may then use ``{run_dir}`` (the folder of the sweep
database), ``{chain}`` (a stable id of the chain) and ``{key}`` (the episode's key), e.g.
``memory_db: "{run_dir}/memory/{chain}.sqlite"``. Outside a curriculum ``{chain}`` is the episode's
key, so every episode gets its own memory. A memory agent given no ``memory_db`` starts every
episode, curriculum steps included, from an empty private memory (the workers reuse agent objects,
and an episode must not depend on what its worker played before): a curriculum carries memory
only in a ``memory_db`` file.

A model's ``servers`` are not part of an episode's identity (its key): an episode moved to another
server is the same episode. Each server runs at most ``max_concurrency`` episodes at once (fewer
while it turns calls away, see :mod:`.routing`); the backend gets the chosen server in its option
``server_option`` (``host``, as the ollama backend names it).

Every problem is reported as :class:`ConfigError` naming the file, the field and what is allowed.
"""

from __future__ import annotations

import re
import tomllib
import types
import typing
from collections.abc import Iterable
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from escagent.agents.registry import Parameters, parameters

#: Placeholders a string option may contain (replaced by the runner).
PLACEHOLDERS = ("{run_dir}", "{chain}", "{key}")
AxisName = Literal["models", "prompts", "encodings", "world_models", "actions"]
#: axis -> the agent options it sets (the first one decides whether the axis applies).
AXIS_OPTIONS: dict[str, tuple[str, ...]] = {
    "models": ("backend", "model", "backend_options"),
    "prompts": ("prompt",),
    "encodings": ("encoding",),
    "world_models": ("nlwm",),
    "actions": ("actions",),
}
#: Error kinds of an LLM call that make an episode a *failure* (retried on resume) rather than a
#: result, by default: the backend failed, not the model.
DEFAULT_FAILURE_KINDS = ("backend_error", "timeout")


class ConfigError(ValueError):
    """A config file is unreadable or invalid; the message names the file and every bad field."""


class ServerSpec(BaseModel):
    """One model server and how many episodes it may run at once."""

    model_config = ConfigDict(extra="forbid")

    url: str = Field(pattern=r"^https?://[^\s/]+", description="e.g. http://gpu-a:11434")
    max_concurrency: int = Field(default=1, ge=1, le=1024)

    @model_validator(mode="before")
    @classmethod
    def _shorthand(cls, data: Any) -> Any:
        return {"url": data} if isinstance(data, str) else data


class Price(BaseModel):
    """What a model's tokens cost, per 1,000 (any currency, used consistently)."""

    model_config = ConfigDict(extra="forbid")

    input_per_1k: float = Field(ge=0.0)
    output_per_1k: float = Field(ge=0.0)

    def cost(self, input_tokens: int, output_tokens: int) -> float:
        return (input_tokens * self.input_per_1k + output_tokens * self.output_per_1k) / 1000.0


class ModelSpec(BaseModel):
    """One entry of the models axis: a backend and a model for it."""

    model_config = ConfigDict(extra="forbid")

    backend: str = "llamacpp"
    model: str | None = None
    label: str | None = Field(
        default=None, description="name in reports; thesis anchors match llama3, qwen, deepseek"
    )
    options: dict[str, Any] = Field(default_factory=dict, description="backend_options")
    servers: list[ServerSpec] | None = Field(default=None, min_length=1)
    server_option: str = Field(default="host", description="backend option naming the server")
    price: Price | None = None

    @model_validator(mode="after")
    def _servers_once(self) -> ModelSpec:
        if self.servers:
            urls = [s.url.rstrip("/") for s in self.servers]
            if len(set(urls)) != len(urls):
                raise ValueError("servers: every server must be listed once")
            if self.server_option in self.options:
                raise ValueError(
                    f"options.{self.server_option} and servers both name the server; keep one"
                )
        return self

    @property
    def name(self) -> str:
        """The label, else the model tag without its size (``llama3:70b`` -> ``llama3``), else
        the backend name."""
        if self.label:
            return self.label
        if self.model:
            return Path(self.model).name.split(":")[0]
        return self.backend


class AgentSpec(BaseModel):
    """One agent of the grid and its fixed options."""

    model_config = ConfigDict(extra="forbid")

    name: str = Field(description="registry name (escagent.agents.AGENTS) or module:Factory")
    label: str | None = Field(default=None, description="name in reports (default: name)")
    options: dict[str, Any] = Field(default_factory=dict)
    axes: list[AxisName] | None = Field(
        default=None, description="axes that apply (default: from the factory's signature)"
    )

    @model_validator(mode="before")
    @classmethod
    def _shorthand(cls, data: Any) -> Any:
        return {"name": data} if isinstance(data, str) else data

    @property
    def display(self) -> str:
        return self.label or self.name


#: Largest seed: seeds reach numpy's and the model servers' seeding code (32-bit signed there).
MAX_SEED = 2**31 - 1
Seed = Annotated[int, Field(ge=0, le=MAX_SEED)]


class Seeds(BaseModel):
    """A range of seeds: ``start, start + 1, ..., start + count - 1``."""

    model_config = ConfigDict(extra="forbid")

    start: Seed = 0
    count: int = Field(ge=1, le=1_000_000)

    @model_validator(mode="after")
    def _in_range(self) -> Seeds:
        if self.start + self.count - 1 > MAX_SEED:
            raise ValueError(f"the last seed {self.start + self.count - 1} passes {MAX_SEED}")
        return self


class Axes(BaseModel):
    """Condition axes. An omitted axis is not multiplied and sets no option (agent default)."""

    model_config = ConfigDict(extra="forbid")

    models: list[ModelSpec] | None = Field(default=None, min_length=1)
    prompts: list[str] | None = Field(default=None, min_length=1)
    encodings: list[str] | None = Field(default=None, min_length=1)
    world_models: list[str] | None = Field(default=None, min_length=1)
    actions: list[str] | None = Field(default=None, min_length=1)

    @field_validator("models", mode="before")
    @classmethod
    def _model_shorthand(cls, value: Any) -> Any:
        """``"llamacpp"`` or ``"ollama:llama3:70b"`` -> ``{backend, model}``."""
        if not isinstance(value, list):
            return value
        out = []
        for item in value:
            if isinstance(item, str):
                backend, _, model = item.partition(":")
                item = {"backend": backend, "model": model or None}
            out.append(item)
        return out


class ExperimentConfig(BaseModel):
    """A validated experiment (see the module docstring)."""

    model_config = ConfigDict(extra="forbid")

    name: str = Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]*$", max_length=80)
    description: str = ""
    levels: list[str] = Field(min_length=1)
    seeds: list[Seed] | Seeds | None = None
    repeats: int | None = Field(default=None, ge=1, description="shorthand for seeds 0..repeats-1")
    agents: list[AgentSpec] = Field(min_length=1)
    axes: Axes = Field(default_factory=Axes)
    curriculum: bool = False
    max_attempts: int = Field(default=3, ge=1, description="tries per episode over all resumes")
    failure_kinds: list[str] = Field(default_factory=lambda: list(DEFAULT_FAILURE_KINDS))

    @field_validator("levels")
    @classmethod
    def _expand_generated_sets(cls, levels: list[str]) -> list[str]:
        """``generated:<set>`` stands for every level of that shipped set."""
        from escagent.levels.generated import expand_levels

        return expand_levels(levels)

    @model_validator(mode="after")
    def _seeds_or_repeats(self) -> ExperimentConfig:
        if self.seeds is not None and self.repeats is not None:
            raise ValueError("give seeds or repeats, not both")
        if isinstance(self.seeds, list) and len(set(self.seeds)) != len(self.seeds):
            raise ValueError("seeds: every seed must be listed once")
        return self

    @property
    def seed_list(self) -> list[int]:
        """The seeds every cell runs with (default: the single seed 0)."""
        if isinstance(self.seeds, Seeds):
            return list(range(self.seeds.start, self.seeds.start + self.seeds.count))
        if isinstance(self.seeds, list):
            return list(self.seeds)
        return list(range(self.repeats or 1))


# ----------------------------------------------------------------------------- loading


class UniqueKeyLoader(yaml.SafeLoader):
    """YAML's safe loader, refusing a key given twice in one mapping (YAML keeps the last one
    silently, so a typo'd duplicate would quietly change the experiment)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if isinstance(key, str | int | float | bool) and key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"key {key!r} is given twice", key_node.start_mark
                )
            seen.add(key)
        return super().construct_mapping(node, deep)


def _read(path: Path) -> Any:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such config file (see `escagent sweep --list`)") from None
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError(f"{path}: cannot read it ({err})") from None
    try:
        if path.suffix.lower() == ".toml":
            return tomllib.loads(text)
        return yaml.load(text, Loader=UniqueKeyLoader)  # a SafeLoader subclass
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{path}: not valid TOML ({err})") from None
    except yaml.YAMLError as err:
        where = getattr(err, "problem_mark", None)
        at = f" at line {where.line + 1}, column {where.column + 1}" if where else ""
        raise ConfigError(f"{path}: not valid YAML{at} ({getattr(err, 'problem', err)})") from None


def set_path(data: dict[str, Any], dotted: str, value: Any) -> None:
    """Set ``data["a"]["b"] = value`` for ``dotted == "a.b"`` (list items by index), creating
    dicts on the way; used by ``escagent sweep --set``."""
    parts = dotted.split(".")
    node: Any = data
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                raise ConfigError(f"--set {dotted}: {part!r} is not an index of a {len(node)}-list")
            if last:
                node[int(part)] = value
            else:
                node = node[int(part)]
        elif isinstance(node, dict):
            if last:
                node[part] = value
            else:
                node = node.setdefault(part, {})
        else:
            raise ConfigError(f"--set {dotted}: {'.'.join(parts[:i])} is not a mapping or list")


def parse_config(
    data: Any,
    source: str = "<config>",
    base_dir: Path | None = None,
    check: bool = True,
    allow_import: bool = False,
) -> ExperimentConfig:
    """Validate parsed config data; ``check`` also verifies levels and agent options.

    An agent named by an import path (``module:Factory``) is refused unless ``allow_import``:
    the sweep would call whatever that names with the config's options (``os:system`` runs a
    command), so a config is code only when its user says so (``escagent sweep --allow-import``).
    """
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: the config must be a mapping of fields, got {_kind(data)}")
    try:
        config = ExperimentConfig.model_validate(data)
    except ValidationError as err:
        raise ConfigError(_format_errors(source, err)) from None
    if not allow_import:
        imported = _import_paths(config)
        if imported:
            raise ConfigError(f"{source}: {len(imported)} problem(s)\n" + _bullets(imported))
    if base_dir is not None:  # level files are named relative to the config, not the cwd
        config.levels = [_beside(name, base_dir) for name in config.levels]
    if check:
        problems = _check_levels(config, base_dir) + _check_agents(config)
        if problems:
            raise ConfigError(f"{source}: {len(problems)} problem(s)\n" + _bullets(problems))
    return config


def load_config(
    path: str | Path,
    overrides: Iterable[tuple[str, Any]] = (),
    check: bool = True,
    allow_import: bool = False,
) -> ExperimentConfig:
    """Read, override (dotted path, value) and validate a config file (or a shipped config's
    name, see :func:`shipped_configs`); ``allow_import`` as in :func:`parse_config`."""
    path = resolve_config_path(path)
    data = _read(path)
    for dotted, value in overrides:
        if not isinstance(data, dict):
            break
        set_path(data, dotted, value)
    return parse_config(data, str(path), path.parent, check, allow_import)


def shipped_configs() -> dict[str, Path]:
    """The configs shipped with the package: name (file stem) -> path."""
    folder = resources.files("escagent.experiments").joinpath("configs")
    return {
        Path(str(p)).stem: Path(str(p))
        for p in sorted(folder.iterdir(), key=lambda p: p.name)
        if p.name.endswith((".yaml", ".yml", ".toml"))
    }


def resolve_config_path(path: str | Path) -> Path:
    """A file path as given, else the shipped config of that name."""
    p = Path(path)
    if p.exists() or p.suffix:
        return p
    shipped = shipped_configs()
    if str(path) in shipped:
        return shipped[str(path)]
    raise ConfigError(
        f"{path}: no such file and no shipped config of that name; shipped: {', '.join(shipped)}"
    )


# ----------------------------------------------------------------------------- checks


def _check_levels(config: ExperimentConfig, base_dir: Path | None) -> list[str]:
    from escagent.levels import LevelError, builtin_names, load_level
    from escagent.levels.loader import GENERATED_PREFIX

    known = builtin_names()
    problems = []
    for i, name in enumerate(config.levels):
        if name in known:
            continue
        if name.startswith(GENERATED_PREFIX):
            try:
                load_level(name)
            except LevelError as err:
                problems.append(f"levels.{i}: {err}")
            continue
        candidate = Path(name) if base_dir is None or Path(name).is_absolute() else base_dir / name
        if candidate.suffix == ".level" and candidate.is_file():
            try:
                load_level(candidate)
            except LevelError as err:
                problems.append(f"levels.{i}: {err}")
            continue
        problems.append(
            f"levels.{i}: {name!r} is neither a built-in level nor a .level file; "
            f"built-in: {', '.join(known)}"
        )
    if config.curriculum and len(config.levels) < 2:
        problems.append("curriculum: a curriculum needs at least two levels")
    return problems


def _beside(name: str, base_dir: Path) -> str:
    """A relative level path that names a file beside the config, as a path that works from any
    folder; every other name unchanged."""
    path = Path(name)
    if path.is_absolute() or path.suffix != ".level" or not (base_dir / path).is_file():
        return name
    return str((base_dir / path).resolve())


def _check_values(
    config: ExperimentConfig, spec: AgentSpec, params: Any, factory: Any, where: str
) -> list[str]:
    """Each fixed option against its parameter's type, then the agent built with them (its own
    checks: ``nlwm: bogus``, negative budgets), so that a bad value fails at load time."""
    from pydantic import TypeAdapter, ValidationError

    problems = []
    for option, value in spec.options.items():
        parameter = params.named.get(option)
        if parameter is None or (isinstance(value, str) and any(p in value for p in PLACEHOLDERS)):
            continue
        try:
            TypeAdapter(parameter.hint).validate_python(value)
        except ValidationError as err:
            message = err.errors(include_url=False)[0].get("msg", "invalid value")
            problems.append(f"{where}.options.{option}: {value!r}: {message}")
        except Exception:  # a hint pydantic cannot check: the build below decides
            continue
    if problems:
        return problems
    for options in _axis_options(config, spec, params):  # fixed options and every axis value
        try:
            factory(**options)
        except Exception as err:  # any refusal of the factory is a config problem
            first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
            problem = f"{where}: the agent refuses its options: {first[:300]}"
            if problem not in problems:
                problems.append(problem)
    return problems


def _axis_options(config: ExperimentConfig, spec: AgentSpec, params: Any) -> list[dict[str, Any]]:
    """The agent's fixed options, then with each value of each axis that applies set in turn
    (every value is checked once; the grid's product adds no new value)."""
    out = [dict(spec.options)]
    for axis in applicable_axes(spec, params):
        for value in getattr(config.axes, axis) or []:
            options = dict(spec.options)
            set_axis_option(options, axis, value)
            out.append(options)
    return out


def set_axis_option(options: dict[str, Any], axis: str, value: Any) -> None:
    """Set one axis value among an agent's options: a model sets the backend, its model and
    backend options; any other axis sets the option it names."""
    if axis == "models":
        options["backend"] = value.backend
        if value.model is not None:
            options["model"] = value.model
        if value.options:
            options["backend_options"] = dict(value.options)
    else:
        options[AXIS_OPTIONS[axis][0]] = value


def _import_paths(config: ExperimentConfig) -> list[str]:
    """Agents named by an import path rather than a registered name."""
    from escagent.agents.base import AGENTS

    return [
        f"agents.{i}.name: {spec.name!r} is an import path, not a registered agent "
        f"({', '.join(sorted(AGENTS))}); a config that imports code runs it: pass "
        "--allow-import if you trust this config"
        for i, spec in enumerate(config.agents)
        if spec.name not in AGENTS and ":" in spec.name
    ]


def resolve_factory(name: str) -> Any:
    """The factory of a registry name or a ``module:Factory`` import path (``ValueError`` says
    what is known): :func:`escagent.agents.registry.resolve`. Import paths are refused earlier,
    by :func:`parse_config`, unless the user allowed them."""
    from escagent.agents.registry import resolve

    return resolve(name, allow_import=True)


#: The options of an agent factory (:func:`escagent.agents.registry.parameters`).
FactoryParameters = Parameters
factory_parameters = parameters


def applicable_axes(spec: AgentSpec, params: FactoryParameters) -> list[str]:
    """The axes that multiply this agent (see the module docstring): those listed in the spec's
    ``axes``, else those whose option the factory names, minus options fixed in ``options``."""
    candidates = list(spec.axes) if spec.axes is not None else list(AXIS_OPTIONS)
    out = []
    for axis in candidates:
        first = AXIS_OPTIONS[axis][0]
        if first in spec.options:
            continue
        if spec.axes is not None or first in params.named:
            out.append(axis)
    return out


def _check_agents(config: ExperimentConfig) -> list[str]:
    problems: list[str] = []
    for i, spec in enumerate(config.agents):
        where = f"agents.{i} ({spec.name})"
        try:
            factory = resolve_factory(spec.name)
            params = factory_parameters(factory)
        except ValueError as err:
            problems.append(f"agents.{i}.name: {err}")
            continue
        allowed = ", ".join(sorted(params.named)) + (
            " (and more: it takes **options)" if params.open else ""
        )
        for option in spec.options:
            if not params.accepts(option):
                problems.append(
                    f"{where}.options.{option}: not an option of this agent; allowed: {allowed}"
                )
        if all(params.accepts(option) for option in spec.options):
            problems += _check_values(config, spec, params, factory, where)
        for axis in applicable_axes(spec, params):
            values = getattr(config.axes, axis)
            needed = [AXIS_OPTIONS[axis][0]]
            if axis == "models" and values and any(m.options for m in values):
                needed.append("backend_options")
            missing = [o for o in needed if not params.accepts(o)]
            if values is not None and missing:
                problems.append(
                    f"{where}.axes: axis {axis} sets option(s) {', '.join(missing)}, which this "
                    f"agent does not take; allowed options: {allowed}"
                )
    if config.axes.models:
        from escagent.backends.registry import discover

        known = discover()
        for i, m in enumerate(config.axes.models):
            if m.backend not in known:
                problems.append(
                    f"axes.models.{i}.backend: unknown backend {m.backend!r}; known: "
                    + ", ".join(sorted(known))
                )
    labels = [s.display for s in config.agents]
    dupes = sorted({x for x in labels if labels.count(x) > 1})
    if dupes:
        problems.append(
            f"agents: {', '.join(dupes)} listed more than once; give each entry its own label"
        )
    return problems


# ----------------------------------------------------------------------------- error messages


def _kind(value: Any) -> str:
    return "nothing (an empty file)" if value is None else type(value).__name__


def _bullets(lines: Iterable[str]) -> str:
    return "\n".join(f"  - {line}" for line in lines)


_FIELD = re.compile(r"[a-z_][a-z0-9_]*")


def _model_at(loc: tuple[Any, ...]) -> type[BaseModel] | None:
    """The pydantic model that holds the field at ``loc`` (for listing allowed fields)."""
    model: Any = ExperimentConfig
    for part in loc:
        if isinstance(part, int) or model is None:
            continue
        if not (isinstance(model, type) and issubclass(model, BaseModel)):
            return None
        field = model.model_fields.get(str(part))
        if field is None:
            return None
        model = _inner_model(field.annotation)
    return model if isinstance(model, type) and issubclass(model, BaseModel) else None


def _inner_model(annotation: Any) -> Any:
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType, list):
        for arg in typing.get_args(annotation):
            found = _inner_model(arg)
            if found is not None:
                return found
        return None
    return (
        annotation if isinstance(annotation, type) and issubclass(annotation, BaseModel) else None
    )


def _format_errors(source: str, err: ValidationError) -> str:
    lines = []
    for e in err.errors():
        loc = tuple(p for p in e["loc"] if isinstance(p, int) or _FIELD.fullmatch(str(p)))
        where = ".".join(str(p) for p in loc) or "(top level)"
        message = e["msg"]
        if e["type"] == "extra_forbidden":
            holder = _model_at(loc[:-1])
            if holder is not None:
                message = "unknown field; allowed: " + ", ".join(holder.model_fields)
        elif e["type"] == "missing":
            message = "required field is missing"
        lines.append(f"{where}: {message}")
    unique = list(dict.fromkeys(lines))
    return f"{source}: {len(unique)} problem(s)\n" + _bullets(unique)
