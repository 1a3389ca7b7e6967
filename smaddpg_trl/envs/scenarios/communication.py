"""`communication` — cooperative communication (MPE ``simple_speaker_listener``) in 3D, N listeners.

An immobile speaker (group ``speaker``, no body) sees the goal colour of every listener and sends
each one a ``message_dim``-dim message (its action, ``[B, 1, max_agents · message_dim]``). The N
listeners (group ``agents``) see every landmark's position and colour and their own message, but
not their goal. Landmark j has colour j. A listener's reward is −d(listener, its goal) /
distance_scale (linear, like eq. 16, instead of MPE's squared distance) plus its safety terms; the
speaker gets the listeners' mean. Success at episode end: the fraction of listeners within
r_uav + r_aim of their goal.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from ..world import World
from .base import Group, Scenario


class Communication(Scenario):
    name = "communication"
    defaults = {"n_obstacles": 2}
    extra_defaults = {"n_landmarks": 3, "message_dim": 3}

    def __init__(self, cfg, max_agents):
        super().__init__(cfg, max_agents)
        for k in ("n_landmarks", "message_dim"):
            v = self.params[k]
            if not (isinstance(v, int) and v >= 1):
                raise ValueError(f"{k} must be an integer >= 1, got {v!r}")
        self.Lc, self.dc = self.params["n_landmarks"], self.params["message_dim"]

    def n_landmarks(self) -> int:
        return self.Lc

    def landmark_count(self, n_agents):
        return torch.full_like(n_agents, self.Lc)

    def groups(self) -> list[Group]:
        listener = self.flight_obs_dim() + self.dc + self.Lc * (3 + self.Lc)
        return [
            Group("agents", self.M, listener),
            Group("speaker", 1, self.M * (self.Lc + 1), action_dim=self.M * self.dc, mobile=False),
        ]

    def reset(self, world: World, n_agents: torch.Tensor):
        c = self.cfg
        pos = torch.empty(world.B, world.E, 3, device=world.device)
        pos[:, : world.U + world.O] = world.sample_separated(world.U + world.O, c.r_uav + c.r_adv + 2 * c.r_critic)
        pos[:, world.landmarks] = world.sample_separated(world.L, 2 * c.d_aim)
        goal = torch.randint(0, self.Lc, (world.B, self.M), device=world.device, generator=world.gen)
        message = torch.zeros(world.B, self.M, self.dc, device=world.device)
        return pos, {"goal": goal, "message": message}

    def extra_commands(self, world, state, actions):
        state["message"] = actions["speaker"].view(world.B, self.M, self.dc)

    def _goal_dist(self, world, state):
        idx = state["goal"].view(world.B, self.M, 1, 1).expand(-1, -1, 1, 3)
        rel = torch.gather(world.rel_ul[:, : self.M], 2, idx).squeeze(2)
        return torch.linalg.vector_norm(rel, dim=-1)

    def observe(self, world, state, goal_idx):
        M, c = self.M, self.cfg
        assigned_rel, _ = self.agent_goal(world, goal_idx)
        colours = torch.eye(self.Lc, device=world.device).expand(world.B, M, -1, -1)
        lm = torch.cat([world.rel_ul[:, :M] / c.distance_scale, colours], dim=-1).flatten(2)
        agents = torch.cat([self.flight_obs(world, slice(0, M), assigned_rel), state["message"], lm], dim=-1)
        mask = self.agent_mask(world)
        goal_colour = F.one_hot(state["goal"], self.Lc).float() * mask.unsqueeze(-1)
        speaker = torch.cat([goal_colour, mask.unsqueeze(-1).float()], dim=-1).view(world.B, 1, -1)
        return {"agents": agents, "speaker": speaker}

    def rewards(self, world, state, goal_idx):
        c = self.cfg
        d = self._goal_dist(world, state)
        mask = self.agent_mask(world)
        task = -d / c.distance_scale
        speaker = (task * mask).sum(-1, keepdim=True) / mask.sum(-1, keepdim=True).clamp_min(1)
        listener = task + world.safety_reward(slice(0, self.M)) if c.safety_terms else task
        return {"agents": listener, "speaker": speaker}

    def info(self, world, state, goal_idx):
        d = self._goal_dist(world, state)
        mask = self.agent_mask(world)
        hit = (d <= self.cfg.d_aim) & mask
        frac = hit.sum(-1, keepdim=True) / mask.sum(-1, keepdim=True).clamp_min(1)
        return {"success": frac.float(), **self.safety_counts(world)}

    def landmark_flags(self, world, state) -> dict[str, torch.Tensor]:
        return {"color": torch.eye(self.Lc, device=world.device).expand(world.B, -1, -1)}
