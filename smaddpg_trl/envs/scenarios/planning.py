"""`planning` — the paper's task (§3, §5): N UAVs, N_T = N targets, N_D moving air obstacles.

Each UAV flies to one target, the one assigned (personality action ``("agents","target")``) or else the nearest
(eq. 16 read literally), rewarded by eq. 20. Success: the fraction of targets with a UAV inside the arrival radius
at the episode's last step; collisions are counted every step.

``coverage_reward`` (default false; ``scenario=planning_spread``): MPE's cooperative navigation (``simple_spread``,
Lowe et al.) reward on eq. 20's terms for every algorithm: one team number, the mean over targets of −d(target, its
closest UAV) / distance_scale + r_a while some UAV is inside its arrival radius, plus each UAV's own safety terms.
Under eq. 20 toward the nearest target, flying there is a local optimum for a learner without an assignment; the team
number pays every target's cover directly. SMADDPG's local critics still learn ``flight_reward``."""

from __future__ import annotations

import torch

from ..world import BIG, World
from .base import Group, InfoKey, Scenario


class Planning(Scenario):
    name = "planning"
    info_keys = (InfoKey("goal_dist"),)  # m: the mean distance of a target to its closest UAV
    extra_defaults = {"coverage_reward": False}

    def __init__(self, cfg, max_agents: int):
        super().__init__(cfg, max_agents)
        if self.params["coverage_reward"]:
            self.shared_reward = ("agents",)  # one team number: SMADDPG's per-slot credit reads the flight return

    def groups(self) -> list[Group]:
        return [Group("agents", self.M, self.flight_obs_dim(), personality=True, obs_masked=True)]

    def reset(self, world: World, n_agents: torch.Tensor, n_landmarks: torch.Tensor):
        return self.separated_layout(world), {}

    def observe(self, world, state, goal_vec):
        return {"agents": self.to_obs(*self.flight_feats(world, self.agents, goal_vec), mask=world.act[self.agents])}

    def rewards(self, world, state, goal_dist):
        if not self.params["coverage_reward"]:
            return {"agents": world.flight_reward(self.agents, goal_dist)}
        c, d = self.cfg, self.cover_dist(world).clamp(max=BIG)
        team = self.masked_mean(-d / c.distance_scale + c.r_arr * (d <= c.d_aim).float(), world.act[world.landmarks])
        return {"agents": team + world.safety_reward(self.agents)}

    def info(self, world, state):
        d = self.cover_dist(world)
        act = world.act[world.landmarks]
        return {"success": self.masked_mean((d <= self.cfg.d_aim).float(), act),
                "goal_dist": self.masked_mean(d.clamp(max=BIG), act),
                **self.safety_counts(world)}
