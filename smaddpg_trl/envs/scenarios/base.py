"""The scenario interface: a scenario places bodies, observes, rewards and judges success.

A scenario never integrates motion (that is `World.step`). It declares its groups (one entry per
TensorDict group, e.g. ``"agents"``, ``"adversary"``, ``"speaker"``), its lead group and its info keys,
and works on batched tensors. The first group is the lead group ``"agents"``: the variable-size UAV
group, ``max_agents`` slots with an active mask, a continuous common action and a discrete personality
action (the landmark to fly to).
World tensors are feature-first with the env batch last (``[3, n, B]``, ``[n, B]``), and so is
everything a scenario returns: observations ``[obs_dim, n, B]``, rewards ``[n, B]``, info ``[1, B]``.
The env transposes once at the end.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from ..config import WorldConfig
from ..world import World

MIN_SEPARATION_CAP = 1000.0
"""`min_separation` when nothing is there to meet (one UAV alone, no obstacles), metres."""


@dataclass(frozen=True)
class Group:
    name: str
    size: int
    obs_dim: int
    action_dim: int = 3
    mobile: bool = True
    """Mobile groups own UAV bodies in the world (in declaration order)."""
    mask_like: str | None = None
    """A body-less group whose slot i is active with slot i of this mobile group (communication's per-listener
    speaker); null: a body-less group's slots are always active."""
    personality: bool = False
    """The group takes a personality action ``(name, "target")`` (a landmark per slot) and gets
    ``assigned`` / ``arrived`` / ``flight_reward`` outputs and the vector to its landmark in its observation."""
    sets: tuple[tuple[str, int, int], ...] = ()
    """Set-valued observations ``(key, set size, features)``: ``(name, key)`` is [B, size, set size, features]
    whose first 3 features are the element's position relative to the UAV and whose last one is its
    presence flag; a set-based network pools over it, so the group's policy does not depend on the set
    size (the adversary's view of every cooperator)."""
    relate: tuple[tuple[str, str], ...] = ()
    """Pairs of set keys ``(a, b)``: the set network lets every element of ``a`` look at the elements of ``b``
    relative to itself (which landmark the cooperators are gathering at)."""
    side: str = "algo"
    """Which learner trains the group: ``algo`` (the cooperating side) or ``adversary_algo`` (the opponents)."""
    assign_step: int | None = None
    """The step at which a global network picks this group's targets unless the side's config sets one
    (null: ``scenario.assign_step``)."""
    obs_masked: bool = False
    """The scenario's observation of this group is already zero on inactive slots (`Scenario.to_obs` with its
    ``mask``): the env then skips its own masking pass over it (the same numbers; a mobile group's observation is
    the largest tensor of a step, and the pass is a full read and write of it)."""


@dataclass(frozen=True)
class InfoKey:
    """A per-episode diagnostic of `Scenario.info` beyond ``success`` and `Scenario.safety_counts`: its value at
    the episode's last step, averaged over episodes in metrics.csv, eval.json and the sweep table."""

    name: str
    rate: bool = False
    """A fraction in [0, 1] judged beside ``success``: its column follows ``success``, it is drawn in the curves,
    shown on the progress bar and tabled by `smaddpg_trl.aggregate` (bounds clipped to [0, 1]). Otherwise a
    value (e.g. metres), logged after ``arrived`` and reported after the safety record."""
    log: bool = True
    """A metrics.csv column; false: eval.json only."""
    label: str = ""
    """A rate's name in the sweep table and the curves."""


class Scenario:
    """A scenario plug-in: one file in this package defining a subclass with a ``name`` (registered on
    definition; `SCENARIOS` imports every module here) and one ``conf/scenario/<name>.yaml``. Its
    Gymnasium id is ``smaddpg_trl/<Name>-v0``, from the file name."""

    name: str = ""
    lead: str = "agents"
    """The cooperating group the team is judged on: its rewards make the logged return, its arrivals ``arrived``,
    its slots the scale (``n_agents``)."""
    info_keys: tuple[InfoKey, ...] = ()
    """What `info` returns beyond ``success`` and `safety_counts`: logging, evaluation and aggregation read this."""
    defaults: dict = {}
    """WorldConfig overrides this scenario applies before the user's."""
    global_context: str | None = None
    """A group whose observation is laid out per agent slot ([B, 1, max_agents * f]) and is appended to
    each agent's token in the global network's input (the same side's knowledge, e.g. the speaker's)."""
    unique_targets: bool = True
    """One UAV per target (the assignment is one-to-one while targets suffice); False where UAVs share goals."""
    extra_defaults: dict = {}
    """Scenario-only parameters (validated in `__init__`), e.g. the number of landmarks."""
    shared_reward: tuple[str, ...] = ()
    """Groups whose task reward is one team number (every slot gets the same): per-slot credit for an
    assignment then comes from each slot's flight return instead (SMADDPG's elite memory)."""
    hidden_flags: dict[str, tuple[str, ...]] = {}
    """Landmark flags a group may not see (its global network's landmark features leave them out)."""

    registry: dict[str, type[Scenario]] = {}

    def __init_subclass__(cls, **kw):
        super().__init_subclass__(**kw)
        if cls.name:
            Scenario.registry[cls.name] = cls

    def __init__(self, cfg: WorldConfig, max_agents: int):
        self.cfg, self.M = cfg, max_agents
        self.params = {**self.extra_defaults, **cfg.extra}
        self.agents = slice(0, max_agents)

    # ----------------------------------------------------------- declaration
    def groups(self) -> list[Group]:
        raise NotImplementedError

    def n_landmarks(self) -> int:
        """Landmark capacity L."""
        return self.M

    def landmark_count(self, n_agents: torch.Tensor) -> torch.Tensor:
        """Default active landmarks per env given the active agents [B] (a reset key may override)."""
        return n_agents

    def flight_obs_dim(self, with_goal: bool = True) -> int:
        """Size of the shared UAV observation built by `flight_obs`."""
        c = self.cfg
        mover = 7 + (3 if c.contact_features else 0)
        return 6 + (3 if with_goal else 0) + mover * (c.k_agents + c.k_obstacles) + 4 * c.k_landmarks

    # ----------------------------------------------------------- per-episode / per-step hooks
    def reset(self, world: World, n_agents: torch.Tensor, n_landmarks: torch.Tensor) -> tuple[torch.Tensor, dict]:
        """Fresh layout for *all* envs (the env merges it under the reset mask); n_agents and
        n_landmarks [B] are the active counts of the new episode.

        Returns body positions [B, E, 3] and a dict of scenario state tensors with batch dim B.
        """
        raise NotImplementedError

    def observe(self, world: World, state: dict, goal_vec: torch.Tensor) -> dict[str, torch.Tensor]:
        """Observations per group [obs_dim, n, B]; goal_vec [3, U, B] points from every UAV to its landmark
        (assigned, or the nearest one), UAVs in world order (the ``agents`` rows first)."""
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
        """Extra per-landmark outputs [B, L, ...] (e.g. which is the goal, colours), fixed for an episode: a compiled
        step repeats what the last reset (or start copy) computed instead of calling this again."""
        return {}

    # ------------------------------------------------------------------ the scripted baseline (scripted.py)
    def scripted_targets(self, env, td, assign) -> torch.Tensor:
        """The landmark each cooperator flies to [B, M]: ``assign(td)``, the Hungarian assignment (min total
        distance) held for the episode, unless the scenario knows better (communication's oracle goal)."""
        return assign(td)

    def scripted_others(self, env, td, fly) -> None:
        """The scripted actions of the scenario's other groups (an adversary, a speaker), set into ``td``;
        ``fly(group, goal)`` is a mobile group's command toward ``goal`` [B, n, 3] with the scripted avoidance."""

    def true_targets(self, td, group: str) -> torch.Tensor | None:
        """The right landmark of every slot of ``group`` [B, n] where the task defines one (communication's
        listeners: each one's goal; deception's adversary: the goal), read from an env output; None where the
        right answer is an optimisation (planning, deception's cooperators: see `smaddpg_trl.assignment`).
        Diagnostics only: no learner reads it."""
        return None

    # ----------------------------------------------------------- shared helpers
    @staticmethod
    def to_obs(*feats: torch.Tensor, mask: torch.Tensor | None = None) -> torch.Tensor:
        """Concatenate feature-first pieces [f_i, n, B] into an observation [sum f_i, n, B], each piece times ``mask``
        [n, B] when one is given (the group's active slots: declare the group ``obs_masked``). Masking the pieces
        rather than the joined tensor lets the compiled step write each one once (under inductor a CPU `cat` is
        always materialised, so a mask after it is one more pass over the whole observation)."""
        if mask is not None:
            feats = [f * mask.unsqueeze(0) for f in feats]
        return torch.cat(feats, 0)

    def flight_feats(self, world: World, rows: slice, goal_vec: torch.Tensor | None) -> list[torch.Tensor]:
        """Local observation pieces of the UAVs in `rows`, with the UAV as origin, fixed size whatever N:

        own velocity / v_max (3), own position in the task region scaled to [-1, 1] (3),
        [vector to its goal / distance_scale (3)], k nearest UAVs (rel pos, rel vel, present),
        k nearest obstacles (rel pos, rel vel, present), k nearest landmarks (rel pos, present); with
        ``contact_features`` each UAV / obstacle also gap now, smallest gap ahead, time to it (before present).
        """
        c = self.cfg
        feats = [world.v[:, rows] / c.v_max, (world.p[:, rows] - world.center) / world.half]
        if goal_vec is not None:
            feats.append(goal_vec[:, rows] / c.distance_scale)
        return feats + [part[:, rows] for part in world.neighbour_parts]

    def separated_layout(self, world: World) -> torch.Tensor:
        """Positions [B, E, 3]: UAVs and obstacles out of each other's critical zones, landmarks
        at least two arrival radii apart (so distinct landmarks are distinct arrivals)."""
        c = self.cfg
        movers = world.sample_separated(world.U + world.O, c.r_uav + c.r_adv + 2 * c.r_critic)
        return torch.cat([movers, world.sample_separated(world.L, 2 * c.d_aim)], 1)

    def cover_dist(self, world: World) -> torch.Tensor:
        """Distance from each landmark to its closest active agent: [L, B] (BIG if none)."""
        return world.closest_uav(self.agents, world.landmarks)

    def safety_counts(self, world: World) -> dict[str, torch.Tensor]:
        """Per-env counts over *all* active UAVs this step (``collisions_agents``: the cooperators only): [1, B]
        float each."""
        return {
            "collisions": world.real_collision.sum(0, keepdim=True),
            # the cooperators' own contacts (with a UAV, the adversary included, or an obstacle): an adversary that
            # flies into an obstacle by itself counts in ``collisions`` but not here
            "collisions_agents": world.real_collision[self.agents].sum(0, keepdim=True),
            "collisions_uav": world.collision_uav.sum(0, keepdim=True),
            "collisions_obstacle": world.collision_obstacle.sum(0, keepdim=True),
            "pseudo_collisions": world.pseudo_collision.sum(0, keepdim=True),
            "out_of_range": world.out_of_range.sum(0, keepdim=True),
            # the closest any two active UAVs' (or a UAV's and an obstacle's) surfaces came this step, metres
            # (capped at MIN_SEPARATION_CAP when a UAV has nothing to meet)
            "min_separation": world.min_gap.amin(0, keepdim=True).clamp(max=MIN_SEPARATION_CAP),
        }

    @staticmethod
    def masked_mean(x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """Mean of x [n, B] over mask [n, B] (float) -> [1, B]."""
        return (x * mask).sum(0, keepdim=True) / mask.sum(0, keepdim=True).clamp_min(1.0)
