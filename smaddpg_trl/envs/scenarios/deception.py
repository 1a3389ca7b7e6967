"""`deception` — physical deception (MPE ``simple_adversary``) in 3D, scaled to N cooperators.

N cooperating UAVs (group ``agents``), N landmarks, one of them the goal (uniform), and one
adversary UAV (group ``adversary``) that does not know which landmark is the goal. As in MPE:

* cooperators share  −min_i d(i, goal) + d(adv, goal)   (distances / distance_scale),
* the adversary gets −d(adv, goal) (linear, like eq. 16, rather than MPE's squared distance),

plus each UAV's own safety terms r_s + r_c + r_o when ``safety_terms`` (air obstacles are on).
Cooperators observe the goal vector; the adversary observes every landmark but not which is the
goal. Success (read at episode end): AG — some cooperator within r_uav + r_aim of the goal;
ADV — the adversary within it.
"""

from __future__ import annotations

import torch

from ..world import BIG, World
from .base import Group, Scenario


class Deception(Scenario):
    name = "deception"

    def groups(self) -> list[Group]:
        return [
            Group("agents", self.M, self.flight_obs_dim() + 3 + 6),
            Group("adversary", 1, self.flight_obs_dim(with_goal=False) + 4 * self.M),
        ]

    def reset(self, world: World, n_agents: torch.Tensor, n_landmarks: torch.Tensor):
        pos = self.separated_layout(world)
        u = torch.rand(world.B, device=world.device, generator=world.gen)
        return pos, {"goal": (u * n_landmarks).long().clamp(max=world.L - 1)}  # uniform over active ones

    def _goal(self, world: World, state: dict):
        """Vectors [3,U,B] and distances [U,B] from every UAV to the goal landmark."""
        vec = world.vec_to(world.uav, world.landmarks, state["goal"].expand(world.U, -1))
        return vec, (vec * vec).sum(0).sqrt()

    def _d_coop(self, world, d):
        """Closest active cooperator's distance to the goal [1, B]."""
        return (d[self.agents] + (1.0 - world.act[self.agents]) * BIG).amin(0, keepdim=True)

    def observe(self, world, state, goal_vec):
        M, c = self.M, self.cfg
        to_goal, _ = self._goal(world, state)
        adv_rel = world.rel[:, :M, M]  # adversary − cooperator, [3, M, B]
        adv_vel = world.v[:, M : M + 1] - world.v[:, :M]
        agents = self.to_obs(*self.flight_feats(world, self.agents, goal_vec), to_goal[:, :M] / c.distance_scale,
                             adv_rel / c.distance_scale, adv_vel / c.v_max)
        present = world.act[world.landmarks].unsqueeze(0)  # [1, L, B]
        lm_rel = world.rel[:, M, world.landmarks] / c.distance_scale  # [3, L, B]
        lm = (torch.cat([lm_rel, torch.ones_like(present)], 0) * present).transpose(0, 1).reshape(-1, 1, world.B)
        adversary = self.to_obs(*self.flight_feats(world, slice(M, M + 1), None), lm)
        return {"agents": agents, "adversary": adversary}

    def rewards(self, world, state, goal_dist):
        M, c = self.M, self.cfg
        _, d = self._goal(world, state)
        d_adv = d[M : M + 1]
        coop = (d_adv - self._d_coop(world, d)) / c.distance_scale
        adv = -d_adv / c.distance_scale
        if c.safety_terms:
            coop = coop + world.safety_reward(self.agents)
            adv = adv + world.safety_reward(slice(M, M + 1))
        return {"agents": coop.expand(M, -1), "adversary": adv}

    def info(self, world, state):
        M, c = self.M, self.cfg
        _, d = self._goal(world, state)
        return {
            "success": (self._d_coop(world, d) <= c.d_aim).float(),
            "adv_success": (d[M : M + 1] <= c.d_aim).float(),
            **self.safety_counts(world),
        }

    def landmark_flags(self, world, state) -> dict[str, torch.Tensor]:
        return {"is_goal": torch.arange(world.L, device=world.device) == state["goal"].unsqueeze(-1)}
