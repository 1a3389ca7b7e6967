"""Structured-config schemas of the training stack (Hydra ConfigStore), and their value checks.

The yaml files under ``conf/`` fill these dataclasses; Hydra rejects a wrong type or an unknown key
when it composes the config, before anything runs. `validate` then checks the ranges and names the
parameter and what is allowed.  Each algorithm registers its own schema (``base_<name>``, in the
groups ``algo`` and ``adversary_algo``) from its own file in `smaddpg_trl.algos`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING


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
    name: str = "csv"
    project: str = "smaddpg_trl"
    mode: str = "auto"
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
    """Save the replay buffers with ``last.pt`` (``replay-<episode>.pt``, ~1 GB at the defaults) so that a
    resumed run continues exactly; false: a resumed run starts with empty buffers and re-warms them."""
    progress: bool = True
    compile_env: bool = False
    threads: int | None = None
    """torch intra-op threads (null: torch's default)."""


@dataclass
class AlgoConfig:
    """Hyper-parameters shared by the DDPG family (Table 1 defaults unless the yaml says why)."""

    name: str = MISSING
    lr: float = 1e-3
    gamma: float = 0.95
    tau: float = 0.01
    batch_size: int = 1024
    hidden: int = 64
    depth: int = 2
    reward_scale: float = 0.1
    sigma_init: float = 0.3
    sigma_end: float = 0.05
    buffer_size: int = 200_000
    max_grad_norm: float | None = None
    share_params: bool = False
    """One actor and one critic shared by a group's slots (BenchMARL's default for homogeneous agents) instead
    of one per slot; a shared centralised critic also reads the slot's one-hot index."""


@dataclass
class Config:
    seed: int = 0
    device: str = "cpu"
    resume: Any = False
    """false, true (this run directory), auto (resume if this directory has a checkpoint, else start: what a
    requeued cluster job wants) or the path of a run directory."""
    scenario: Any = MISSING
    algo: Any = MISSING
    adversary_algo: Any = MISSING
    schedule: Any = MISSING
    logger: Any = MISSING
    trainer: TrainerConfig = field(default_factory=TrainerConfig)
    out_dir: str | None = None
    """Where outputs go; null: Hydra's run directory."""


def register_configs() -> None:
    from .algos import ALGOS

    cs = ConfigStore.instance()
    cs.store(name="base_config", node=Config)
    cs.store(group="scenario", name="base_scenario", node=ScenarioConfig)
    cs.store(group="schedule", name="base_schedule", node=ScheduleConfig)
    cs.store(group="logger", name="base_logger", node=LoggerConfig)
    for name, cls in ALGOS.items():
        for group in ("algo", "adversary_algo"):
            cs.store(group=group, name=f"base_{name}", node=cls.config_class)


class ConfigError(ValueError):
    """A configuration value out of its allowed range (printed as one line, exit 2)."""


def validate(cfg) -> None:
    """Range checks that a schema cannot express; raise `ConfigError` naming the key and the allowed range."""
    from .algos import ALGOS
    from .envs import SCENARIOS

    def need(ok: bool, key: str, allowed: str, value) -> None:
        if not ok:
            raise ConfigError(f"{key} must be {allowed}, got {value!r}")

    sc, tr = cfg.scenario, cfg.trainer
    need(sc.name in SCENARIOS, "scenario.name", f"one of {sorted(SCENARIOS)}", sc.name)
    for group in ("algo", "adversary_algo"):
        a = cfg[group]
        need(a.name in ALGOS, f"{group}.name", f"one of {sorted(ALGOS)}", a.name)
        need(a.lr > 0, f"{group}.lr", "> 0", a.lr)
        need(0 < a.gamma <= 1, f"{group}.gamma", "in (0, 1]", a.gamma)
        need(0 < a.tau <= 1, f"{group}.tau", "in (0, 1]", a.tau)
        need(a.batch_size > 0, f"{group}.batch_size", "> 0", a.batch_size)
        need(a.reward_scale > 0, f"{group}.reward_scale", "> 0", a.reward_scale)
        need(a.buffer_size >= a.batch_size, f"{group}.buffer_size", f">= batch_size ({a.batch_size})",
             a.buffer_size)
    if cfg.algo.get("rank") == "relative":  # training rounds are whole groups of rollouts of one start state
        k = cfg.algo.start_group
        need(k >= 2 and tr.num_envs % k == 0, "algo.start_group", f">= 2 and a divisor of trainer.num_envs "
             f"({tr.num_envs})", k)
    need(tr.episodes > 0, "trainer.episodes", "> 0", tr.episodes)
    need(tr.num_envs > 0, "trainer.num_envs", "> 0", tr.num_envs)
    need(tr.checkpoint_every > 0, "trainer.checkpoint_every", "> 0", tr.checkpoint_every)
    need(tr.eval_episodes >= 0, "trainer.eval_episodes", ">= 0", tr.eval_episodes)
    need(tr.updates_per_step >= 0, "trainer.updates_per_step", ">= 0", tr.updates_per_step)
    need(sc.n_agents >= 1, "scenario.n_agents", ">= 1", sc.n_agents)
    for i, p in enumerate(cfg.schedule.phases):
        need(len(p) == 2 and p[0] >= 1 and p[1] >= 1, f"schedule.phases[{i}]", "[scale >= 1, episodes >= 1]",
             list(p))
    if sc.max_agents is not None:
        need(sc.max_agents >= 1, "scenario.max_agents", ">= 1", sc.max_agents)
        fixed = not cfg.schedule.phases
        need(not fixed or sc.n_agents <= sc.max_agents, "scenario.n_agents",
             f"<= scenario.max_agents ({sc.max_agents})", sc.n_agents)
        scales = schedule_scales(cfg)
        need(max(scales) <= sc.max_agents, "schedule.phases", f"scales <= scenario.max_agents ({sc.max_agents})",
             scales)
    need(sc.assign_step >= 0, "scenario.assign_step", ">= 0", sc.assign_step)


def schedule_scales(cfg) -> list[int]:
    """The scales a run trains at: the schedule's phases, or ``scenario.n_agents`` for ``fixed``."""
    return [p[0] for p in cfg.schedule.phases] or [cfg.scenario.n_agents]


def max_agents(cfg) -> int:
    return cfg.scenario.max_agents or max(schedule_scales(cfg))


def restore_config(stored: dict):
    """A checkpoint's config on today's schemas: keys added since it was written take their defaults."""
    from omegaconf import OmegaConf

    from .algos import ALGOS

    base = OmegaConf.structured(Config)
    for key, cls in (("scenario", ScenarioConfig), ("schedule", ScheduleConfig), ("logger", LoggerConfig)):
        base[key] = OmegaConf.structured(cls)
    for key in ("algo", "adversary_algo"):
        name = stored[key]["name"]
        if name not in ALGOS:
            raise ConfigError(f"the checkpoint's {key} {name!r} is not an installed algorithm ({sorted(ALGOS)})")
        base[key] = OmegaConf.structured(ALGOS[name].config_class)
    return OmegaConf.merge(base, stored)
