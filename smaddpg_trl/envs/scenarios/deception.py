"""`deception` — physical deception (MPE ``simple_adversary``) in 3D, scaled to N cooperators.

N cooperators (``agents``) and N landmarks, one the goal; one ``adversary`` that does not know which. The task
reward, the same for every algorithm and side: MPE's terms (the cooperators share −min_i d(i, goal) + d(adv, goal),
the adversary gets −d(adv, goal); linear, / distance_scale) plus eq. 18's r_a in zero-sum form (``arrival_reward``,
default true: eq. 20 has it; false: MPE's distance-only form, ``scenario=deception_mpe``). No safety terms by
default: the 16 m pseudo-collision zone is wider than the 10 m arrival radius, so they would make staying away from
the goal reward-optimal. The adversary sees the cooperators and landmarks as sets, so it runs at any N. Success:
AG, some cooperator within r_uav + r_aim of the goal; ADV, the adversary within it."""

from __future__ import annotations

import torch

from ..world import BIG, World
from .base import Group, InfoKey, Scenario


class Deception(Scenario):
    name = "deception"
    defaults = {"safety_terms": False}  # MPE's simple_adversary (see the module docstring)
    info_keys = (InfoKey("adv_success", rate=True, label="adv. success"),  # the adversary within reach of the goal
                 InfoKey("goal_dist"),  # m: the closest cooperator's distance to the goal
                 InfoKey("adv_goal_dist"))  # m: the adversary's
    shared_reward = ("agents",)  # the cooperators' task reward is one team number
    hidden_flags = {"adversary": ("is_goal",)}
    extra_defaults = {"arrival_reward": True}

    def groups(self) -> list[Group]:
        M = self.M
        return [
            Group("agents", M, self.flight_obs_dim() + 3 + 6, personality=True, obs_masked=True),
            # its landmark is picked once the cooperators' headings give the goal away, not at the reset
            Group("adversary", 1, self.flight_obs_dim(), personality=True, side="adversary_algo", assign_step=10,
                  obs_masked=True, sets=(("uav_set", M, 7), ("landmark_set", self.n_landmarks(), 4)),
                  relate=(("landmark_set", "uav_set"),)),
        ]

    def scripted_others(self, env, td, fly) -> None:
        """The scripted adversary heads for the landmark nearest to it (avoiding as the scripted cooperators do)."""
        lm, adv = td["landmarks", "position"], td["adversary", "position"]
        d = (adv - lm).norm(dim=-1) + (~td["landmarks", "mask"]) * 1e9
        nearest = torch.gather(lm, 1, d.argmin(-1).view(-1, 1, 1).expand(-1, 1, 3))
        td["adversary", "action"] = fly("adversary", nearest)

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
        adv_rel = world.rel_to(slice(0, M), M)  # adversary − cooperator, [3, M, B]
        adv_vel = world.v[:, M : M + 1] - world.v[:, :M]
        agents = self.to_obs(*self.flight_feats(world, self.agents, goal_vec), to_goal[:, :M] / c.distance_scale,
                             adv_rel / c.distance_scale, adv_vel / c.v_max, mask=world.act[:M])
        adversary = self.to_obs(*self.flight_feats(world, slice(M, M + 1), goal_vec), mask=world.act[M : M + 1])
        return {"agents": agents, "adversary": adversary}

    def observe_sets(self, world, state):
        M, c = self.M, self.cfg
        coop = world.act[:M].unsqueeze(0)  # [1, M, B]
        rel_v = (world.v[:, :M] - world.v[:, M : M + 1]) / c.v_max
        uav = torch.cat([world.rel_to(M, slice(0, M)) / c.distance_scale * coop, rel_v * coop, coop], 0)
        present = world.act[world.landmarks].unsqueeze(0)  # [1, L, B]
        lm = torch.cat([world.rel_to(M, world.landmarks) / c.distance_scale * present, present], 0)
        return {("adversary", "uav_set"): uav.permute(2, 1, 0).unsqueeze(1),
                ("adversary", "landmark_set"): lm.permute(2, 1, 0).unsqueeze(1)}

    def rewards(self, world, state, goal_dist):
        M, c = self.M, self.cfg
        _, d = self._goal(world, state)
        d_adv = d[M : M + 1]
        d_coop = self._d_coop(world, d)
        coop = (d_adv - d_coop) / c.distance_scale
        adv = -d_adv / c.distance_scale
        if self.params["arrival_reward"]:  # eq. 18's r_a beside MPE's distance terms, mirrored for the cooperators
            adv_in = c.r_arr * (d_adv <= c.d_aim).float()
            coop = coop + c.r_arr * (d_coop <= c.d_aim).float() - adv_in
            adv = adv + adv_in
        if c.safety_terms:
            coop = coop + world.safety_reward(self.agents)
            adv = adv + world.safety_reward(slice(M, M + 1))
        elif c.adversary_contacts:  # eq. 17's real-contact term alone (WorldConfig.adversary_contacts)
            adv = adv + c.r_col * world.real_collision[M : M + 1]
        return {"agents": coop.expand(M, -1), "adversary": adv}

    def info(self, world, state):
        M, c = self.M, self.cfg
        _, d = self._goal(world, state)
        d_coop = self._d_coop(world, d)
        return {
            "success": (d_coop <= c.d_aim).float(),
            "adv_success": (d[M : M + 1] <= c.d_aim).float(),
            "goal_dist": d_coop.clamp(max=BIG),
            "adv_goal_dist": d[M : M + 1],
            **self.safety_counts(world),
        }

    def true_targets(self, td, group):
        """The adversary's right pick is the goal [B, 1]; the cooperators' is an optimisation (None)."""
        if group != "adversary":
            return None
        return td.get(("landmarks", "is_goal")).float().argmax(-1, keepdim=True)

    def landmark_flags(self, world, state) -> dict[str, torch.Tensor]:
        return {"is_goal": torch.arange(world.L, device=world.device) == state["goal"].unsqueeze(-1)}
