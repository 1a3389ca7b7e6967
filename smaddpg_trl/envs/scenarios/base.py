"""The scenario interface: a scenario places bodies, observes, rewards and judges success; `World.step` moves them.

It declares its groups (the first is the lead group ``"agents"``: ``max_agents`` UAV slots with an active mask, a
continuous and a personality action), its lead group and its info keys. Everything it returns is feature-first with
the env batch last, as the world's tensors (observations ``[obs_dim, n, B]``, rewards ``[n, B]``, info ``[1, B]``)."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from ..config import WorldConfig
from ..world import World

MIN_SEPARATION_CAP = 1000.0  # `min_separation` (m) when nothing is there to meet (one UAV alone, no obstacles)


@dataclass(frozen=True)
class Group:
    """One TensorDict group of a scenario: its slots, observation and action sizes and what it takes part in."""

    name: str
    size: int
    obs_dim: int
    action_dim: int = 3
    mobile: bool = True  # owns UAV bodies in the world (in declaration order)
    mask_like: str | None = None  # body-less: slot i is active with slot i of this group (null: always active)
    personality: bool = False  # takes a personality action (name, "target"); gets assigned, arrived, flight_reward
    sets: tuple[tuple[str, int, int], ...] = ()
    """Set observations ``(key, set size, features)``: ``(name, key)`` [B, size, set size, features], relative position
    first and presence flag last, pooled by a set network (the policy runs at any N)."""
    relate: tuple[tuple[str, str], ...] = ()  # set keys (a, b): each element of a attends to b relative to itself
    side: str = "algo"  # the learner that trains the group: algo (the cooperating side) or adversary_algo
    assign_step: int | None = None  # when a global network picks its targets (null: scenario.assign_step)
    obs_masked: bool = False  # the observation is zero on inactive slots (`to_obs`'s mask): the env skips its pass


@dataclass(frozen=True)
class InfoKey:
    """A diagnostic of `Scenario.info` beyond ``success`` and `Scenario.safety_counts`: its value at the episode's
    last step, averaged over episodes in metrics.csv, eval.json and the sweep table."""

    name: str
    rate: bool = False  # a fraction in [0, 1] logged, drawn, tabled after success; else a value logged after arrived
    log: bool = True  # a metrics.csv column; false: eval.json only
    label: str = ""  # a rate's name in the sweep table and the curves


class Scenario:
    """A scenario plug-in: a subclass with a ``name`` (registered on definition) in one file of this package and one
    ``conf/scenario/<name>.yaml``; its Gymnasium id is ``smaddpg_trl/<Name>-v0``."""

    name: str = ""
    lead: str = "agents"  # the group judged: its rewards are the logged return, its slots the scale (n_agents)
    info_keys: tuple[InfoKey, ...] = ()  # what `info` returns beyond success and `safety_counts`
    defaults: dict = {}  # WorldConfig overrides applied before the user's
    global_context: str | None = None  # a group whose per-slot observation joins each agent's global-network token
    unique_targets: bool = True  # one UAV per target (a one-to-one assignment); False where UAVs share goals
    extra_defaults: dict = {}  # scenario-only parameters: a bool default takes true / false, an int one ints >= 1
    shared_reward: tuple[str, ...] = ()  # groups with one team reward: per-slot credit comes from the flight return
    hidden_flags: dict[str, tuple[str, ...]] = {}  # landmark flags a group's global network may not see

    registry: dict[str, type[Scenario]] = {}

    def __init_subclass__(cls, **kw):
        super().__init_subclass__(**kw)
        if cls.name:
            Scenario.registry[cls.name] = cls

    def __init__(self, cfg: WorldConfig, max_agents: int):
        self.cfg, self.M = cfg, max_agents
        self.params = {**self.extra_defaults, **cfg.extra}
        self.agents = slice(0, max_agents)
        for k, default in self.extra_defaults.items():
            v = self.params[k]
            if isinstance(default, bool) and not isinstance(v, bool):
                raise ValueError(f"{k} must be true or false, got {v!r}")
            if type(default) is int and not (isinstance(v, int) and v >= 1):
                raise ValueError(f"{k} must be an integer >= 1, got {v!r}")

    def groups(self) -> list[Group]:
        raise NotImplementedError

    def n_landmarks(self) -> int:
        """Landmark capacity L."""
        return self.M

    def landmark_count(self, n_agents: torch.Tensor) -> torch.Tensor:
        """Active landmarks per env [B] given the active agents [B]."""
        return n_agents

    def flight_obs_dim(self) -> int:
        """Size of the shared UAV observation built by `flight_feats`."""
        return 9 + 7 * (self.cfg.k_agents + self.cfg.k_obstacles) + 4 * self.cfg.k_landmarks

    def reset(self, world: World, n_agents: torch.Tensor, n_landmarks: torch.Tensor) -> tuple[torch.Tensor, dict]:
        """A fresh layout of every env for the active counts [B]: positions [B, E, 3] and state tensors (batch last)."""
        raise NotImplementedError

    def observe(self, world: World, state: dict, goal_vec: torch.Tensor) -> dict[str, torch.Tensor]:
        """Observations per group [obs_dim, n, B]; goal_vec [3, U, B]: from every UAV to its landmark (`UAVEnv`'s)."""
        raise NotImplementedError

    def observe_sets(self, world: World, state: dict) -> dict[tuple[str, str], torch.Tensor]:
        """The groups' set observations (`Group.sets`), batch-first [B, n, set size, features]."""
        return {}

    def rewards(self, world: World, state: dict, goal_dist: torch.Tensor) -> dict[str, torch.Tensor]:
        """Task rewards per group [n, B]; goal_dist [U, B] is every UAV's distance to its landmark."""
        raise NotImplementedError

    def info(self, world: World, state: dict) -> dict[str, torch.Tensor]:
        """Root diagnostics, each [1, B] float: ``success``, `safety_counts` and the declared `info_keys`."""
        raise NotImplementedError

    def extra_commands(self, world: World, state: dict, actions: dict[str, torch.Tensor]) -> None:
        """Consume non-flight actions (e.g. the speaker's message) into `state`."""

    def landmark_flags(self, world: World, state: dict) -> dict[str, torch.Tensor]:
        """Extra per-landmark outputs [B, L, ...], fixed for an episode (a compiled step reuses the last reset's)."""
        return {}

    def scripted_targets(self, env, td, assign) -> torch.Tensor:
        """The scripted baseline's landmark per cooperator [B, M]: ``assign(td)``, the Hungarian assignment."""
        return assign(td)

    def scripted_others(self, env, td, fly) -> None:
        """Set the scripted actions of the other groups into ``td``; ``fly(group, goal)`` is a mobile group's
        command toward ``goal`` [B, n, 3] with the scripted avoidance."""

    def true_targets(self, td, group: str) -> torch.Tensor | None:
        """The right landmark [B, n] of every slot of ``group`` (diagnostics); None where it is an optimisation."""
        return None

    @staticmethod
    def to_obs(*feats: torch.Tensor, mask: torch.Tensor | None = None) -> torch.Tensor:
        """Concatenate pieces [f_i, n, B] into [sum f_i, n, B], each times ``mask`` [n, B] when given (declare the group
        ``obs_masked``): a compiled step writes each piece once; a mask after the CPU `cat` (materialised) is a pass."""
        if mask is not None:
            feats = [f * mask.unsqueeze(0) for f in feats]
        return torch.cat(feats, 0)

    def flight_feats(self, world: World, rows: slice, goal_vec: torch.Tensor) -> list[torch.Tensor]:
        """The local observation pieces of the UAVs in `rows`, fixed size whatever N: own velocity / v_max, position in
        the task region in [-1, 1], vector to its goal / distance_scale, the k nearest UAVs, obstacles and landmarks."""
        c = self.cfg
        feats = [world.v[:, rows] / c.v_max, (world.p[:, rows] - world.center) / world.half,
                 goal_vec[:, rows] / c.distance_scale]
        return feats + [part[:, rows] for part in world.neighbour_parts]

    def separated_layout(self, world: World) -> torch.Tensor:
        """Positions [B, E, 3]: UAVs and obstacles outside each other's critical zones, landmarks 2 arrivals apart."""
        c = self.cfg
        movers = world.sample_separated(world.U + world.O, c.r_uav + c.r_adv + 2 * c.r_critic)
        return torch.cat([movers, world.sample_separated(world.L, 2 * c.d_aim)], 1)

    def cover_dist(self, world: World) -> torch.Tensor:
        """Distance from each landmark to its closest active agent [L, B] (BIG if none)."""
        return world.closest_uav(self.agents, world.landmarks)

    def safety_counts(self, world: World) -> dict[str, torch.Tensor]:
        """Per-env counts over all active UAVs this step, [1, B] float each."""
        return {
            "collisions": world.real_collision.sum(0, keepdim=True),
            # the cooperators' own contacts: an adversary alone in an obstacle counts in ``collisions`` only
            "collisions_agents": world.real_collision[self.agents].sum(0, keepdim=True),
            "collisions_uav": world.collision_uav.sum(0, keepdim=True),
            "collisions_obstacle": world.collision_obstacle.sum(0, keepdim=True),
            "pseudo_collisions": world.pseudo_collision.sum(0, keepdim=True),
            "out_of_range": world.out_of_range.sum(0, keepdim=True),
            # the closest surface gap of any two active bodies this step, metres
            "min_separation": world.min_gap.amin(0, keepdim=True).clamp(max=MIN_SEPARATION_CAP),
        }

    @staticmethod
    def masked_mean(x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """Mean of x [n, B] over mask [n, B] (float) -> [1, B]."""
        return (x * mask).sum(0, keepdim=True) / mask.sum(0, keepdim=True).clamp_min(1.0)
