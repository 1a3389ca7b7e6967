"""Set-based and joint networks for the DDPG family's actors and critics.

* `SetNet` — a DeepSets network (Zaheer et al. 2017) for a group whose observation includes sets
  (the deception adversary sees *every* cooperator and every landmark, as MPE's adversary does).
  Each element passes a shared MLP φ; the elements are pooled by a masked mean and a masked max
  (presence = the element's last feature), and the pooled codes join the flat observation (and, in a
  critic, the action) in an MLP head. The output does not depend on the order of the elements nor
  on how many there are, so a policy trained at N = 6 runs at N = 12. No well-kept library ships a
  masked DeepSets block for TensorDict inputs (TorchRL's `MultiAgentMLP` pools nothing; BenchMARL's
  `Deepsets` model needs its own model config stack), hence this small module.
* `JointInput` — the input of a MADDPG critic as in Lowe et al. (2017): every agent's observation
  (and sets) and action, of every group in the env (both sides: speaker *and* listeners, cooperators
  *and* adversary), masked where a slot is inactive, flattened into one vector and given to each of
  the critic's slots.
"""

from __future__ import annotations

import torch
from torch import nn


def _mlp(i: int, o: int, hidden: int, depth: int) -> nn.Sequential:
    layers, d = [], i
    for _ in range(depth):
        layers += [nn.Linear(d, hidden), nn.ReLU()]
        d = hidden
    layers.append(nn.Linear(d, o))
    return nn.Sequential(*layers)


class SetNet(nn.Module):
    """``forward(obs [*, d], *sets [*, S_k, f_k], *extra [*, e_j]) -> [*, out]``.

    Args:
        obs_dim: size of the flat observation.
        set_dims: feature size of each set (the last feature is the presence flag, 0 or 1).
        out_dim: output size.
        extra_dim: total size of the flat inputs after the sets (a critic's action).
    """

    def __init__(self, obs_dim: int, set_dims: list[int], out_dim: int, extra_dim: int = 0, hidden: int = 64,
                 depth: int = 2, set_hidden: int = 32):
        super().__init__()
        self.n_sets = len(set_dims)
        # φ runs once per element (B x set size rows): a narrower φ keeps the set group's update as cheap as
        # a 2x64 MLP's (measured: 2x64 φ made the 1-slot adversary's update 75 ms, twice the 6-slot cooperators')
        self.phi = nn.ModuleList(nn.Sequential(nn.Linear(f, set_hidden), nn.ReLU(), nn.Linear(set_hidden, set_hidden),
                                               nn.ReLU()) for f in set_dims)
        self.head = _mlp(obs_dim + extra_dim + 2 * set_hidden * self.n_sets, out_dim, hidden, depth)

    def forward(self, obs: torch.Tensor, *rest: torch.Tensor) -> torch.Tensor:
        sets, extra = rest[: self.n_sets], rest[self.n_sets :]
        feats = [obs]
        for phi, s in zip(self.phi, sets):
            present = s[..., -1:]  # [*, S, 1]
            h = phi(s) * present
            count = present.sum(-2).clamp_min(1.0)
            mean = h.sum(-2) / count
            # h >= 0 (ReLU), so absent elements (zeroed) never win the max; an empty set pools to 0
            feats += [mean, h.amax(-2)]
        return self.head(torch.cat(feats + list(extra), -1))


class JointInput(nn.Module):
    """Concatenate every group's masked ``[observation, *sets flattened, action]`` into one vector
    [*, F] and repeat it for the ``n_slots`` slots of the critic's own group: [*, n_slots, F].

    ``layout``: for each group, in the order of the inputs, how many set tensors follow its
    observation; each group's inputs are ``observation, *sets, action, mask``.
    """

    def __init__(self, layout: list[int], n_slots: int, slot_ids: bool = False):
        super().__init__()
        # slot_ids: append each slot's one-hot index, so that one critic shared by the slots still gives each
        # agent its own Q (listeners have rewards of their own)
        self.layout, self.n_slots, self.slot_ids = layout, n_slots, slot_ids

    def forward(self, *inputs: torch.Tensor) -> torch.Tensor:
        parts, i = [], 0
        for n_sets in self.layout:
            obs, sets, act, mask = inputs[i], inputs[i + 1 : i + 1 + n_sets], inputs[i + 1 + n_sets], \
                inputs[i + 2 + n_sets]
            i += 3 + n_sets
            x = torch.cat([obs, *[s.flatten(-2) for s in sets], act], -1) * mask.unsqueeze(-1).to(obs.dtype)
            parts.append(x.flatten(-2))  # [*, n_h * f_h]
        joint = torch.cat(parts, -1)
        out = joint.unsqueeze(-2).expand(*joint.shape[:-1], self.n_slots, joint.shape[-1])
        if self.slot_ids:
            eye = torch.eye(self.n_slots, dtype=joint.dtype, device=joint.device)
            out = torch.cat([out, eye.expand(*joint.shape[:-1], self.n_slots, self.n_slots)], -1)
        return out


def joint_dim(groups) -> int:
    """F of `JointInput` for env groups (`smaddpg_trl.envs.scenarios.Group`)."""
    return sum(g.size * (g.obs_dim + sum(s * f for _, s, f in g.sets) + g.action_dim) for g in groups)
