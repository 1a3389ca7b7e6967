"""How good a one-to-one assignment is: its total UAV–target distance over the Hungarian optimum of the same layout
(`scipy.optimize.linear_sum_assignment`), and reference assignments. Diagnostics only: no learner reads them."""

from __future__ import annotations

import numpy as np
import torch
from scipy.optimize import linear_sum_assignment


def hungarian(uav: torch.Tensor, uav_mask: torch.Tensor, lm: torch.Tensor,
              lm_mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The Hungarian optimum per env: (assignment [B, M], each active UAV to a distinct active target, inactive
    slots 0; its total distance [B], float64)."""
    cost = torch.cdist(uav.double(), lm.double()).cpu().numpy()  # [B, M, L]
    um, lmm = uav_mask.cpu().numpy(), lm_mask.cpu().numpy()
    total, picks = np.zeros(len(cost)), np.zeros(um.shape, dtype=np.int64)
    for b in range(len(cost)):  # a few dozen small matrices, once per round: scipy's C solver per env
        rows, cols = np.flatnonzero(um[b]), np.flatnonzero(lmm[b])
        r, k = linear_sum_assignment(cost[b][rows][:, cols])
        total[b] = cost[b][rows[r], cols[k]].sum()
        picks[b, rows[r]] = cols[k]
    return torch.from_numpy(picks).to(uav.device), torch.from_numpy(total)


def greedy_nearest(uav: torch.Tensor, uav_mask: torch.Tensor, lm: torch.Tensor, lm_mask: torch.Tensor) -> torch.Tensor:
    """Reference: each UAV in index order takes its nearest target not yet taken (while any is free) [B, M]."""
    B, M = uav_mask.shape
    d = torch.cdist(uav.double(), lm.double()).masked_fill(~lm_mask.unsqueeze(1), float("inf"))
    taken = torch.zeros_like(lm_mask)
    out = torch.zeros(B, M, dtype=torch.long, device=uav.device)
    for i in range(M):  # M is small; vectorised over the envs
        free_left = (lm_mask & ~taken).any(-1, keepdim=True)
        a = d[:, i].masked_fill(taken & free_left, float("inf")).argmin(-1)
        out[:, i] = a
        taken = taken | (torch.nn.functional.one_hot(a, lm_mask.shape[1]).bool() & uav_mask[:, i : i + 1])
    return out


def random_assignment(uav_mask: torch.Tensor, lm_mask: torch.Tensor, generator: torch.Generator | None = None
                      ) -> torch.Tensor:
    """Reference: a uniformly random one-to-one assignment of the active UAVs to as many active targets [B, M]."""
    B, L = lm_mask.shape
    keys = torch.rand(B, L, generator=generator, device=lm_mask.device).masked_fill(~lm_mask, 2.0)
    perm = keys.argsort(-1)  # active targets first, in random order
    M = uav_mask.shape[1]
    return perm[:, :M] if M <= L else torch.cat([perm, perm[:, : M - L]], 1)


def target_distance(uav: torch.Tensor, lm: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """|uav_i − lm[targets_i]| per UAV [B, M] (float64); uav [B, M, 3], lm [B, L, 3], targets [B, M]."""
    goal = torch.gather(lm.double(), 1, targets.clamp_min(0).unsqueeze(-1).expand(*targets.shape, 3))
    return (uav.double() - goal).norm(dim=-1)


def ratio(uav, uav_mask, lm, lm_mask, targets, optimum: torch.Tensor | None = None) -> torch.Tensor:
    """Σ over active UAVs of |uav_i − lm[targets_i]| over the Hungarian optimum, per env [B] (1 = optimal)."""
    opt = hungarian(uav, uav_mask, lm, lm_mask)[1] if optimum is None else optimum
    total = (target_distance(uav, lm, targets) * uav_mask.double()).sum(-1)
    return total.cpu() / opt.clamp_min(1e-9)


def straight_line(uav, uav_mask, lm, lm_mask, targets: torch.Tensor, radius: float) -> torch.Tensor:
    """Mean over the active UAVs of the straight-line distance to their target's arrival radius, per env [B]."""
    d = (target_distance(uav, lm, targets) - radius).clamp_min(0.0) * uav_mask
    return (d.sum(-1) / uav_mask.sum(-1).clamp_min(1)).cpu()


def decision_layout(td, group: str):
    """(positions, mask of ``group``'s UAVs, landmark positions, landmark mask) of an env output."""
    return (td.get((group, "position")), td.get((group, "mask")), td.get(("landmarks", "position")),
            td.get(("landmarks", "mask")))
