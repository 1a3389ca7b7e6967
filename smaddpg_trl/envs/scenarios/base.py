"""The scenario interface: a scenario places bodies, observes, rewards and judges success.

A scenario never integrates motion (that is `World.step`). It declares its groups (one entry per
TensorDict group, e.g. ``"agents"``, ``"adversary"``, ``"speaker"``) and works on batched tensors.
The first group is always ``"agents"``: the variable-size UAV group, ``max_agents`` slots with an
active mask, a continuous common action and a discrete personality action (the landmark to fly to).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from ..config import WorldConfig
from ..world import World


@dataclass(frozen=True)
class Group:
    name: str
    size: int
    obs_dim: int
    action_dim: int = 3
    mobile: bool = True
    """Mobile groups own UAV bodies in the world (in declaration order)."""


class Scenario:
    name: str = ""
    defaults: dict = {}
    """WorldConfig overrides this scenario applies before the user's."""
    extra_defaults: dict = {}
    """Scenario-only parameters (validated in `__init__`), e.g. the number of landmarks."""

    def __init__(self, cfg: WorldConfig, max_agents: int):
        self.cfg, self.M = cfg, max_agents
        self.params = {**self.extra_defaults, **cfg.extra}

    # ----------------------------------------------------------- declaration
    def groups(self) -> list[Group]:
        raise NotImplementedError

    def n_landmarks(self) -> int:
        """Landmark capacity L."""
        return self.M

    def landmark_count(self, n_agents: torch.Tensor) -> torch.Tensor:
        """Active landmarks per env given the active agents [B]."""
        return n_agents

    def flight_obs_dim(self, with_goal: bool = True) -> int:
        """Size of the shared UAV observation built by `flight_obs`."""
        c = self.cfg
        return 6 + (3 if with_goal else 0) + 7 * c.k_agents + 7 * c.k_obstacles + 4 * c.k_landmarks

    # ----------------------------------------------------------- per-episode / per-step hooks
    def reset(self, world: World, n_agents: torch.Tensor) -> tuple[torch.Tensor, dict]:
        """Fresh layout for *all* envs (the env merges it under the reset mask).

        Returns body positions [B, E, 3] (landmarks and UAVs; obstacles may be left to the default)
        and a dict of scenario state tensors with batch dim B (e.g. the goal landmark).
        """
        raise NotImplementedError

    def observe(self, world: World, state: dict, goal_idx: torch.Tensor) -> dict[str, torch.Tensor]:
        raise NotImplementedError

    def rewards(self, world: World, state: dict, goal_idx: torch.Tensor) -> dict[str, torch.Tensor]:
        raise NotImplementedError

    def info(self, world: World, state: dict, goal_idx: torch.Tensor) -> dict[str, torch.Tensor]:
        """Root diagnostics, each [B, 1]: at least ``success``."""
        raise NotImplementedError

    def extra_commands(self, world: World, state: dict, actions: dict[str, torch.Tensor]) -> None:
        """Consume non-flight actions (e.g. the speaker's message) into `state`."""

    # ----------------------------------------------------------- shared helpers
    def flight_obs(self, world: World, sl: slice, goal_rel: torch.Tensor | None) -> torch.Tensor:
        """Local observation of the UAVs in `sl`, with the UAV as origin, fixed size whatever N:

        own velocity / v_max (3), own position in the task region scaled to [-1, 1] (3),
        [vector to its goal / distance_scale (3)], k nearest UAVs (rel pos, rel vel, present),
        k nearest obstacles (rel pos, rel vel, present), k nearest landmarks (rel pos, present).
        """
        c = self.cfg
        vel, pos = world.vel[:, sl], world.pos[:, sl]
        parts = [vel / c.v_max, (pos - world.center) / world.half]
        if goal_rel is not None:
            parts.append(goal_rel / c.distance_scale)
        rel_v = world.vel.unsqueeze(1) - vel.unsqueeze(2)  # [B,n,E,3]
        u, o = world.uav, world.obstacles
        parts.append(world.nearest(world.rel_uu[:, sl], world.d_uu[:, sl], rel_v[:, :, u], c.k_agents))
        parts.append(world.nearest(world.rel_uo[:, sl], world.d_uo[:, sl], rel_v[:, :, o], c.k_obstacles))
        parts.append(world.nearest(world.rel_ul[:, sl], world.d_ul[:, sl], None, c.k_landmarks))
        return torch.cat(parts, dim=-1)

    @staticmethod
    def gather_points(points: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
        """points [B, L, 3], idx [B, n] -> [B, n, 3]."""
        return torch.gather(points, 1, idx.unsqueeze(-1).expand(*idx.shape, 3))

    def agent_goal(self, world: World, goal_idx: torch.Tensor):
        """Goal vector and distance of each agent to the landmark it flies to: [B,M,3], [B,M]."""
        rel = torch.gather(world.rel_ul[:, : self.M], 2,
                           goal_idx.view(*goal_idx.shape, 1, 1).expand(*goal_idx.shape, 1, 3)).squeeze(2)
        return rel, torch.linalg.vector_norm(rel, dim=-1)

    def agent_mask(self, world: World) -> torch.Tensor:
        return world.active[:, : self.M]

    def safety_counts(self, world: World) -> dict[str, torch.Tensor]:
        """Per-env counts over *all* active UAVs this step: [B, 1] float each."""
        u = world.uav
        return {
            "collisions": world.real_collision[:, u].sum(-1, keepdim=True).float(),
            "pseudo_collisions": world.pseudo_collision[:, u].sum(-1, keepdim=True).float(),
            "out_of_range": world.out_of_range[:, u].sum(-1, keepdim=True).float(),
        }

    def landmark_flags(self, world: World, state: dict) -> dict[str, torch.Tensor]:
        """Extra per-landmark outputs [B, L, ...] (e.g. which is the goal, colours)."""
        return {}
