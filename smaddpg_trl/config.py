"""Structured-config schemas (Hydra ConfigStore) and their range checks.

Hydra rejects a wrong type, an unknown key or a value outside a `Choice` when it composes the config; `validate` then
checks ranges, naming the parameter and what is allowed (algorithms bring ``base_<name>`` and `AlgoConfig.checks`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from .algos import ALGOS
from .cli import Choice
from .envs import SCENARIOS
from .envs.config import WorldConfig
from .flight import FlightConfig
from .flight import checks as flight_checks

LoggerName = Choice("LoggerName", "csv wandb")
WandbMode = Choice("WandbMode", "auto online offline disabled")


@dataclass
class ScenarioConfig:
    name: str = MISSING
    n_agents: int = 6
    """Active cooperating UAVs (the ``fixed`` schedule's scale)."""
    max_agents: int | None = None
    """Agent slots; null: the largest scale the schedule uses."""
    assign_step: int = 0
    """Step of the episode at which the global network picks the targets (held for the episode)."""
    world: dict[str, Any] = field(default_factory=dict)
    """`make_env` overrides (WorldConfig fields or the scenario's own parameters)."""


@dataclass
class ScheduleConfig:
    name: str = "fixed"
    phases: list[list[int]] = field(default_factory=list)
    """[[scale, episodes], ...]; empty: always ``scenario.n_agents``."""
    cycle: bool = True
    """Repeat the phases (else the last one holds)."""


@dataclass
class LoggerConfig:
    name: LoggerName = LoggerName.csv
    project: str = "smaddpg_trl"
    mode: WandbMode = WandbMode.auto
    """wandb: ``auto`` (online when an API key is configured, else offline), ``online``, ``offline``, ``disabled``."""
    entity: str | None = None


@dataclass
class TrainerConfig:
    episodes: int = 16000
    """Total training episodes (one env-episode each; a round of ``num_envs`` envs yields num_envs)."""
    num_envs: int = 64
    checkpoint_every: int = 2000
    """Episodes between checkpoints (also written at the end)."""
    updates_per_step: int = 1
    """Local-network updates per env step of all ``num_envs`` envs (64 frames per update by default)."""
    warmup_frames: int = 4096
    """Transitions in the replay buffer before the first update."""
    eval_episodes: int = 1000
    """Greedy evaluation episodes after training, written to ``eval.json`` (0: none)."""
    checkpoint_buffer: bool = True
    """Save the replay buffers with ``last.pt`` (~1 GB) so that a resume is exact; false: a resume re-warms them."""
    progress: bool = True
    compile_env: bool | None = None
    """Step the training env through `torch.compile` (~3x faster after a 35-50 s cold compile; floats differ in the
    last bits). null: when the run has `COMPILE_ENV_STEPS` env steps. Evaluation always steps eagerly."""
    threads: int | None = None
    """torch intra-op threads (null: torch's default)."""


@dataclass
class Config:
    seed: int = 0
    device: str = "cpu"
    resume: Any = False
    """false, true (this run directory), auto (resume if it has a checkpoint, else start) or a run directory."""
    scenario: Any = MISSING
    algo: Any = MISSING
    adversary_algo: Any = MISSING
    schedule: Any = MISSING
    logger: Any = MISSING
    trainer: TrainerConfig = field(default_factory=TrainerConfig)
    flight: FlightConfig = field(default_factory=FlightConfig)
    """The collision-free training recipe (`smaddpg_trl.flight`, conf/flight/); all off by default."""
    out_dir: str | None = None
    """Where outputs go; null: Hydra's run directory."""


COMPILE_ENV_STEPS = 10_000  # env steps (episodes / num_envs x max_steps) from which a cold compile pays


def env_compiles(cfg) -> bool:
    """Whether the training env of ``cfg`` steps through `torch.compile` (`TrainerConfig.compile_env`)."""
    tr = cfg.trainer
    if tr.compile_env is not None:
        return bool(tr.compile_env)
    steps = cfg.scenario.world.get("max_steps", WorldConfig.max_steps)
    return -(-tr.episodes // tr.num_envs) * steps >= COMPILE_ENV_STEPS


SCHEMAS = {"scenario": ScenarioConfig, "schedule": ScheduleConfig, "logger": LoggerConfig}
"""The config groups of one schema each (an algorithm group takes its algorithm's, ``base_<name>``)."""
CONF = Path(__file__).resolve().parents[1] / "conf"


def register_configs() -> None:
    cs = ConfigStore.instance()
    cs.store(name="base_config", node=Config)
    for group, schema in SCHEMAS.items():
        cs.store(group=group, name=f"base_{group}", node=schema)
    for name, cls in ALGOS.items():
        for group in ("algo", "adversary_algo"):
            cs.store(group=group, name=f"base_{name}", node=cls.config_class)
    for path in sorted((CONF / "algo").glob("*.yaml")):  # the adversary side's choices are conf/algo's yamls
        cs.store(group="adversary_algo", name=path.stem, node=OmegaConf.load(path))


class ConfigError(ValueError):
    """A configuration value out of its allowed range (printed as one line, exit 2)."""


def validate(cfg) -> None:
    """Range checks that a schema cannot express; raise `ConfigError` naming the key and the allowed range."""
    def need(ok: bool, key: str, allowed: str, value) -> None:
        if not ok:
            raise ConfigError(f"{key} must be {allowed}, got {value!r}")

    sc, tr = cfg.scenario, cfg.trainer
    need(sc.name in SCENARIOS, "scenario.name", f"one of {sorted(SCENARIOS)}", sc.name)
    for group in ("algo", "adversary_algo"):
        a = cfg[group]
        need(a.name in ALGOS, f"{group}.name", f"one of {sorted(ALGOS)}", a.name)
        for ok, key, allowed, value in ALGOS[a.name].config_class.checks(a):  # the algorithm's own ranges
            need(ok, f"{group}.{key}", allowed, value)
    if cfg.algo.get("rank") == "relative":  # training rounds are whole groups of rollouts of one start state
        k = cfg.algo.start_group
        need(k >= 2 and tr.num_envs % k == 0, "algo.start_group", f">= 2 and a divisor of trainer.num_envs "
             f"({tr.num_envs})", k)
    for key, low in (("episodes", 1), ("num_envs", 1), ("checkpoint_every", 1), ("eval_episodes", 0),
                     ("updates_per_step", 0)):
        need(tr[key] >= low, f"trainer.{key}", "> 0" if low else ">= 0", tr[key])
    need(sc.n_agents >= 1, "scenario.n_agents", ">= 1", sc.n_agents)
    for i, p in enumerate(cfg.schedule.phases):
        need(len(p) == 2 and p[0] >= 1 and p[1] >= 1, f"schedule.phases[{i}]", "[scale >= 1, episodes >= 1]", list(p))
    if sc.max_agents is not None:
        need(sc.max_agents >= 1, "scenario.max_agents", ">= 1", sc.max_agents)
        need(bool(cfg.schedule.phases) or sc.n_agents <= sc.max_agents, "scenario.n_agents",  # fixed: its scale
             f"<= scenario.max_agents ({sc.max_agents})", sc.n_agents)
        scales = schedule_scales(cfg)
        need(max(scales) <= sc.max_agents, "schedule.phases", f"scales <= scenario.max_agents ({sc.max_agents})",
             scales)
    need(sc.assign_step >= 0, "scenario.assign_step", ">= 0", sc.assign_step)
    for ok, key, allowed, value in flight_checks(cfg.flight):
        need(ok, f"flight.{key}", allowed, value)


def adapt_defaults(cfg, user_keys: set[str]) -> list[str]:
    """A default that clashes with a key the user set adapts to it (SMADDPG's ``start_group`` must divide
    ``trainer.num_envs``); returns what changed, to be shown. A clash no default resolves names the user's key."""
    notes, n = [], cfg.trainer.num_envs
    for side in ("algo", "adversary_algo"):
        a = cfg[side]
        if a.get("rank") != "relative" or f"{side}.start_group" in user_keys or n < 1 or n % a.start_group == 0:
            continue
        if (fit := max((d for d in range(2, a.start_group + 1) if n % d == 0), default=None)) is None:
            raise ConfigError(f"trainer.num_envs must have a divisor in [2, {side}.start_group={a.start_group}] for "
                              f"{side}={a.name} (it compares rollouts of one start state; or set {side}.start_group), "
                              f"got {n}")
        notes.append(f"{side}.start_group {a.start_group} -> {fit} (a divisor of trainer.num_envs={n})")
        a.start_group = fit
    return notes


def schedule_scales(cfg) -> list[int]:
    """The scales a run trains at: the schedule's phases, or ``scenario.n_agents`` for ``fixed``."""
    return [p[0] for p in cfg.schedule.phases] or [cfg.scenario.n_agents]


def max_agents(cfg) -> int:
    return cfg.scenario.max_agents or max(schedule_scales(cfg))


def restore_config(stored: dict):
    """A checkpoint's config on the current schemas: keys it lacks take their defaults."""
    base = OmegaConf.structured(Config)
    for key, schema in SCHEMAS.items():
        base[key] = OmegaConf.structured(schema)
    for key in ("algo", "adversary_algo"):
        if (name := stored[key]["name"]) not in ALGOS:
            raise ConfigError(f"the checkpoint's {key} {name!r} is not an installed algorithm ({sorted(ALGOS)})")
        base[key] = OmegaConf.structured(ALGOS[name].config_class)
    try:
        return OmegaConf.merge(base, stored)
    except OmegaConfBaseException as e:  # a key this version lacks (or a value its schema refuses): one line
        raise ConfigError(f"the run's stored config does not fit this version at {e.full_key}: "
                          f"{e.msg.splitlines()[0]}") from None
