"""`deception` — physical deception (MPE ``simple_adversary``) in 3D, scaled to N cooperators.

N cooperating UAVs (group ``agents``), N landmarks, one of them the goal (uniform), and one
adversary UAV (group ``adversary``) that does not know which landmark is the goal. As in MPE:

* cooperators share  −min_i d(i, goal) + d(adv, goal)   (distances / distance_scale),
* the adversary gets −d(adv, goal) (linear, like eq. 16, rather than MPE's squared distance),

plus each UAV's own safety terms r_s + r_c + r_o when ``safety_terms`` (air obstacles are on).
Cooperators observe the goal vector; the adversary observes every landmark but not which is the
goal. Success at episode end: AG — some cooperator within r_uav + r_aim of the goal; ADV — the
adversary within it.
"""

from __future__ import annotations

import torch

from ..world import World
from .base import Group, Scenario


class Deception(Scenario):
    name = "deception"

    def groups(self) -> list[Group]:
        return [
            Group("agents", self.M, self.flight_obs_dim() + 3 + 6),
            Group("adversary", 1, self.flight_obs_dim(with_goal=False) + 4 * self.M),
        ]

    def reset(self, world: World, n_agents: torch.Tensor):
        c = self.cfg
        pos = torch.empty(world.B, world.E, 3, device=world.device)
        pos[:, : world.U + world.O] = world.sample_separated(world.U + world.O, c.r_uav + c.r_adv + 2 * c.r_critic)
        pos[:, world.landmarks] = world.sample_separated(world.L, 2 * c.d_aim)
        u = torch.rand(world.B, device=world.device, generator=world.gen)
        goal = (u * n_agents).long().clamp(max=self.M - 1)
        return pos, {"goal": goal}

    def _goal(self, world: World, state: dict):
        """Vectors and distances from every UAV to the goal landmark: [B,U,3], [B,U]."""
        g = state["goal"].view(-1, 1, 1, 1).expand(-1, world.U, 1, 3)
        rel = torch.gather(world.rel_ul, 2, g).squeeze(2)
        return rel, torch.linalg.vector_norm(rel, dim=-1)

    def observe(self, world, state, goal_idx):
        M = self.M
        goal_rel, _ = self._goal(world, state)
        assigned_rel, _ = self.agent_goal(world, goal_idx)
        adv_rel = world.rel_uu[:, :M, M]  # adversary − cooperator
        adv_vel = world.vel[:, M : M + 1] - world.vel[:, :M]
        c = self.cfg
        agents = torch.cat([self.flight_obs(world, slice(0, M), assigned_rel), goal_rel[:, :M] / c.distance_scale,
                            adv_rel / c.distance_scale, adv_vel / c.v_max], dim=-1)
        lm_rel = world.rel_ul[:, M : M + 1]  # [B,1,L,3]
        present = torch.isfinite(world.d_ul[:, M : M + 1]).unsqueeze(-1)
        lm = (torch.cat([lm_rel / c.distance_scale, present.float()], -1) * present).flatten(2)
        adversary = torch.cat([self.flight_obs(world, slice(M, M + 1), None), lm], dim=-1)
        return {"agents": agents, "adversary": adversary}

    def rewards(self, world, state, goal_idx):
        M, c = self.M, self.cfg
        _, d = self._goal(world, state)
        d_coop = torch.where(self.agent_mask(world), d[:, :M], float("inf")).amin(-1, keepdim=True)
        d_adv = d[:, M : M + 1]
        coop = (-d_coop + d_adv) / c.distance_scale
        adv = -d_adv / c.distance_scale
        if c.safety_terms:
            coop = coop + world.safety_reward(slice(0, M))
            adv = adv + world.safety_reward(slice(M, M + 1))
        return {"agents": coop.expand(-1, M), "adversary": adv}

    def info(self, world, state, goal_idx):
        M, c = self.M, self.cfg
        _, d = self._goal(world, state)
        d_coop = torch.where(self.agent_mask(world), d[:, :M], float("inf")).amin(-1, keepdim=True)
        return {
            "success": (d_coop <= c.d_aim).float(),
            "adv_success": (d[:, M : M + 1] <= c.d_aim).float(),
            **self.safety_counts(world),
        }

    def landmark_flags(self, world, state) -> dict[str, torch.Tensor]:
        is_goal = torch.arange(world.L, device=world.device) == state["goal"].unsqueeze(-1)
        return {"is_goal": is_goal}
