"""`planning` — the paper's task (§3, §5): N UAVs, N_T = N targets, N_D moving air obstacles.

Each UAV flies to one target; the reward is eq. 20 with respect to the UAV's target — the one it
was assigned (personality action ``("agents","target")``) or, when nothing is assigned, the
nearest one (eq. 16 read literally). Success at the end of an episode is the fraction of targets
with a UAV inside the arrival radius; collisions are counted every step.
"""

from __future__ import annotations

import torch

from ..world import World
from .base import Group, Scenario


class Planning(Scenario):
    name = "planning"

    def groups(self) -> list[Group]:
        return [Group("agents", self.M, self.flight_obs_dim())]

    def reset(self, world: World, n_agents: torch.Tensor):
        c = self.cfg
        pos = torch.empty(world.B, world.E, 3, device=world.device)
        movers = world.sample_separated(world.U + world.O, c.r_uav + c.r_adv + 2 * c.r_critic)
        pos[:, : world.U + world.O] = movers
        pos[:, world.landmarks] = world.sample_separated(world.L, 2 * c.d_aim)
        return pos, {}

    def observe(self, world, state, goal_idx):
        goal_rel, _ = self.agent_goal(world, goal_idx)
        return {"agents": self.flight_obs(world, slice(0, self.M), goal_rel)}

    def rewards(self, world, state, goal_idx):
        _, d = self.agent_goal(world, goal_idx)
        return {"agents": world.flight_reward(slice(0, self.M), d)}

    def info(self, world, state, goal_idx):
        cover = world.d_ul[:, : self.M].amin(1)  # [B, L]: closest active UAV to each target
        lm_act = world.active[:, world.landmarks]
        covered = (cover <= self.cfg.d_aim) & lm_act
        frac = covered.sum(-1, keepdim=True) / lm_act.sum(-1, keepdim=True).clamp_min(1)
        return {"success": frac.float(), **self.safety_counts(world)}
