"""Scripted controllers: a classical baseline and a policy for renders and smoke tests.

`ScriptedPolicy` assigns targets with the Hungarian algorithm (`scipy.optimize.linear_sum_assignment`
on UAV–landmark distances; per env on the CPU, so it is for evaluation and renders, not for the
training hot loop) and flies each UAV straight at its target with a short-range repulsion from
obstacles and other UAVs. In ``deception`` the cooperators cover one landmark each and the
adversary heads for the nearest landmark; in ``communication`` listeners fly to the goal the
speaker would name (the policy reads the scenario state — a privileged oracle, for pictures).
"""

from __future__ import annotations

import numpy as np
import torch
from scipy.optimize import linear_sum_assignment
from tensordict import TensorDictBase

from .env import UAVEnv


class ScriptedPolicy:
    def __init__(self, env: UAVEnv, repulse: float = 12.0):
        self.env, self.repulse = env, repulse
        self.assignment: torch.Tensor | None = None

    def assign(self, td: TensorDictBase) -> torch.Tensor:
        """Hungarian assignment of active agents to active landmarks [B, M] (min total distance)."""
        env = self.env
        p = td["agents", "position"].cpu().numpy()
        lm = td["landmarks", "position"].cpu().numpy()
        am, lmm = td["agents", "mask"].cpu().numpy(), td["landmarks", "mask"].cpu().numpy()
        out = np.zeros(am.shape, dtype=np.int64)
        for b in range(p.shape[0]):
            ia, il = np.flatnonzero(am[b]), np.flatnonzero(lmm[b])
            cost = np.linalg.norm(p[b][ia][:, None] - lm[b][il][None], axis=-1)  # [agents, landmarks]
            rows, cols = linear_sum_assignment(cost)
            out[b, ia[rows]] = il[cols]
            rest = np.setdiff1d(np.arange(len(ia)), rows)  # more agents than landmarks: nearest
            out[b, ia[rest]] = il[cost[rest].argmin(-1)] if len(rest) else out[b, ia[rest]]
        return torch.as_tensor(out, device=env.device)

    def _fly(self, pos, goal, others, others_mask):
        """Velocity command in [-1, 1]^3: toward the goal, away from anything too close."""
        to_goal = goal - pos
        d = to_goal.norm(dim=-1, keepdim=True)
        cmd = to_goal / d.clamp_min(1e-6) * torch.clamp(d / 20.0, max=1.0)
        rel = pos.unsqueeze(-2) - others.unsqueeze(-3)  # [B, n, m, 3]
        dist = rel.norm(dim=-1, keepdim=True)
        push = rel / dist.clamp_min(1e-6) * torch.clamp(1.0 - dist / self.repulse, min=0.0)
        push = (push * others_mask.unsqueeze(-2).unsqueeze(-1) * (dist > 1e-3)).sum(-2)  # mask [B, 1, m, 1]
        cmd = cmd + 1.5 * push
        return cmd / cmd.norm(dim=-1, keepdim=True).clamp_min(1.0)

    def __call__(self, td: TensorDictBase) -> TensorDictBase:
        env, sc = self.env, self.env.scenario
        if self.assignment is None or (td["step_count"] == 0).any():
            self.assignment = sc.scripted_targets(env, td, self.assign)  # held for the episode
        target = self.assignment
        lm = td["landmarks", "position"]
        goal = torch.gather(lm, 1, target.unsqueeze(-1).expand(*target.shape, 3))
        bodies = [td["agents", "position"], td["obstacles", "position"]]
        masks = [td["agents", "mask"], td["obstacles", "mask"]]
        for g in env.groups[1:]:
            if g.mobile:
                bodies.append(td[g.name, "position"])
                masks.append(td[g.name, "mask"])
        others, omask = torch.cat(bodies, 1), torch.cat(masks, 1).float()
        td["agents", "action"] = self._fly(td["agents", "position"], goal, others, omask)
        td["agents", "target"] = target
        sc.scripted_others(env, td, self._fly, others, omask)  # the scenario's other groups
        return td
