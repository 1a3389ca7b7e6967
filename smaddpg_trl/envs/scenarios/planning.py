"""`planning` — the paper's task (§3, §5): N UAVs, N_T = N targets, N_D moving air obstacles.

Each UAV flies to one target, the one assigned (personality action ``("agents","target")``) or else the nearest
(eq. 16 read literally), rewarded by eq. 20. Success: the fraction of targets with a UAV inside the arrival radius
at the episode's last step; collisions are counted every step.
"""

from __future__ import annotations

import torch

from ..world import BIG, World
from .base import Group, InfoKey, Scenario


class Planning(Scenario):
    name = "planning"
    info_keys = (InfoKey("goal_dist"),)  # m: the mean distance of a target to its closest UAV

    def groups(self) -> list[Group]:
        return [Group("agents", self.M, self.flight_obs_dim(), personality=True, obs_masked=True)]

    def reset(self, world: World, n_agents: torch.Tensor, n_landmarks: torch.Tensor):
        return self.separated_layout(world), {}

    def observe(self, world, state, goal_vec):
        return {"agents": self.to_obs(*self.flight_feats(world, self.agents, goal_vec), mask=world.act[self.agents])}

    def rewards(self, world, state, goal_dist):
        return {"agents": world.flight_reward(self.agents, goal_dist)}

    def info(self, world, state):
        d = self.cover_dist(world)
        act = world.act[world.landmarks]
        return {"success": self.masked_mean((d <= self.cfg.d_aim).float(), act),
                "goal_dist": self.masked_mean(d.clamp(max=BIG), act),
                **self.safety_counts(world)}
