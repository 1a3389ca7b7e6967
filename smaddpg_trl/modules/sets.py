"""Set-based and joint networks for the DDPG family's actors and critics.

* `SetNet`: DeepSets (Zaheer et al. 2017) for a group that observes sets (the deception adversary sees every
  cooperator and landmark): a shared MLP φ per element, masked mean and max pooling, an MLP head. Independent of the
  elements' order and number, so a policy trained at N = 6 runs at N = 12 (`MultiAgentMLP` pools nothing).
* `JointInput`: a MADDPG critic's input (Lowe et al. 2017): every agent's masked observation, sets and action, of
  both sides, flattened into one vector for each of the critic's slots."""

from __future__ import annotations

import torch
from torch import nn
from torchrl.modules import MLP


def relu_mlp(i: int, o: int, hidden: int, depth: int, last: bool = False) -> MLP:
    """TorchRL's `MLP` with ReLUs (``last``: after the output layer too)."""
    return MLP(in_features=i, out_features=o, depth=depth, num_cells=hidden, activation_class=nn.ReLU,
               activate_last_layer=last)


def _pool(h: torch.Tensor, present: torch.Tensor) -> torch.Tensor:
    """Masked mean and max over the element dim (-2) of h [*, S, c] >= 0 with presence [*, S, 1]: [*, 2c]."""
    h = h * present
    mean = h.sum(-2) / present.sum(-2).clamp_min(1.0)
    # h >= 0 (ReLU), so absent elements (zeroed) never win the max; an empty set pools to 0
    return torch.cat([mean, h.amax(-2)], -1)


class SetNet(nn.Module):
    """``forward(obs [*, d], *sets [*, S_k, f_k], *extra [*, e_j]) -> [*, out]``.

    ``set_dims``: each set's feature size (features 0-2: position relative to the observer; the last: presence).
    ``extra_dim``: the flat inputs after the sets (a critic's action). ``relate``: pairs ``(i, j)``: each element of
    set i also pools over set j's elements as seen from it (which landmark the cooperators gather at, which
    independent pooling cannot express)."""

    def __init__(self, obs_dim: int, set_dims: list[int], out_dim: int, extra_dim: int = 0, hidden: int = 64,
                 depth: int = 2, set_hidden: int = 32, relate: tuple = ()):
        super().__init__()
        self.n_sets, self.relate = len(set_dims), tuple(relate)
        self.phi = nn.ModuleList(relu_mlp(f, set_hidden, set_hidden, 1, last=True) for f in set_dims)
        # per pair one linear layer + ReLU, factorised: W [p_j − p_i, x_j] + b = (W_p p_j + W_x x_j + b) − W_p p_i,
        # so the B x S_i x S_j pair tensor is a broadcast difference, never a matmul input
        pair_hidden = set_hidden // 2
        self.pair = nn.ModuleList(nn.Linear(set_dims[j] - 1, pair_hidden) for _, j in self.relate)
        self.mix = nn.ModuleList(nn.Sequential(nn.Linear(set_hidden + 2 * pair_hidden, set_hidden), nn.ReLU())
                                 for _ in self.relate)
        self.head = relu_mlp(obs_dim + extra_dim + 2 * set_hidden * self.n_sets, out_dim, hidden, depth)

    def forward(self, obs: torch.Tensor, *rest: torch.Tensor) -> torch.Tensor:
        return self.head(torch.cat([self.embed(obs, *rest[: self.n_sets]), *rest[self.n_sets :]], -1))

    def embed(self, obs: torch.Tensor, *sets: torch.Tensor) -> torch.Tensor:
        """The flat observation and every set's pooled code, before the head (`FusedSetDDPG` shares it)."""
        codes = [phi(s) for phi, s in zip(self.phi, sets)]  # [*, S_k, c] per element
        for (i, j), pair, mix in zip(self.relate, self.pair, self.mix):
            a, b = sets[i], sets[j]  # [*, S_i, f_i], [*, S_j, f_j]
            present = b[..., -1:]  # [*, S_j, 1]
            # [*, S_j, h] = W_p p_j + W_x x_j + b; absent elements at −inf, so that relu(· − v) is 0 for them
            u = pair(b[..., :-1]).masked_fill(present <= 0, float("-inf"))
            v = a[..., :3] @ pair.weight[:, :3].T  # [*, S_i, h] = W_p p_i (W_p: on relative positions)
            # j's elements seen from each i, relu(u_j − v_i), pooled over j by mean and max (as `_pool`). The max
            # needs no pair tensor: max_j relu(u_j − v_i) = relu(max_j u_j − v_i) (both maps are monotone)
            mean = torch.relu(u.unsqueeze(-3) - v.unsqueeze(-2)).sum(-2) / present.sum(-2, keepdim=True).clamp_min(1.0)
            seen = torch.cat([mean, torch.relu(u.amax(-2, keepdim=True) - v)], -1)  # [*, S_i, 2h]
            codes[i] = mix(torch.cat([codes[i], seen], -1))
        return torch.cat([obs] + [_pool(h, s[..., -1:]) for h, s in zip(codes, sets)], -1)


class JointInput(nn.Module):
    """Every group's masked ``[observation, *sets flattened, action]`` in one vector [*, F], repeated for the
    ``n_slots`` slots of the critic's own group (index ``own`` in ``layout``): [*, n_slots, F].

    ``layout``: per group, how many set tensors follow its observation (inputs: ``observation, *sets, action, mask``).
    Slot i's copy carries slot i's action's gradient alone (∇_{a_i} Q_i, Lowe et al.'s eq. 5). ``slot_ids``: each slot's
    one-hot index appended (a shared critic still gives each agent its own Q). ``rotate`` (`ego_groups`): per group,
    whether slot c's copy lists its slots from c on (c, c + 1, …, c − 1): a shared critic sees its own agent first."""

    def __init__(self, layout: list[int], n_slots: int, slot_ids: bool = False, own: int | None = None,
                 rotate: tuple[bool, ...] | None = None):
        super().__init__()
        self.layout, self.n_slots, self.slot_ids, self.own = layout, n_slots, slot_ids, own
        self.rotate = tuple(rotate) if rotate is not None else (False,) * len(layout)

    def forward(self, *inputs: torch.Tensor) -> torch.Tensor:
        parts, i = [], 0
        # copy c, position j: slot (c + j) mod n (not a buffer: the loss's functional parameters would take it up)
        ar = torch.arange(self.n_slots, device=inputs[0].device).unsqueeze(-1)
        roll = (ar + ar.T) % self.n_slots
        for k, n_sets in enumerate(self.layout):
            obs, *sets, act, mask = inputs[i : i + 3 + n_sets]
            i += 3 + n_sets
            feats = [obs, *[s.flatten(-2) for s in sets]]
            m = mask.unsqueeze(-1).to(obs.dtype)
            if k == self.own and act.requires_grad:
                # copy c, slot j: a_j's value, with a_j's gradient only where j == c
                live = torch.eye(act.shape[-2], dtype=act.dtype, device=act.device).unsqueeze(-1)
                act_c = act.detach().unsqueeze(-3) + live * (act - act.detach()).unsqueeze(-3)  # [*, n, n, a]
                x = torch.cat([*[f.unsqueeze(-3).expand(*act_c.shape[:-1], f.shape[-1]) for f in feats], act_c],
                              -1) * m.unsqueeze(-3)
                if self.rotate[k]:
                    x = x[..., ar, roll, :]  # copy c keeps its own gradient pattern, reordered
                parts.append(x.flatten(-2))  # [*, n_slots, n_h * f_h]
            elif self.rotate[k]:  # [*, n_slots (copy), n_h (position), f_h]
                parts.append((torch.cat([*feats, act], -1) * m)[..., roll, :].flatten(-2))
            else:
                x = (torch.cat([*feats, act], -1) * m).flatten(-2)
                parts.append(x.unsqueeze(-2).expand(*x.shape[:-1], self.n_slots, x.shape[-1]))
        out = torch.cat(parts, -1)
        if self.slot_ids:
            eye = torch.eye(self.n_slots, dtype=out.dtype, device=out.device)
            out = torch.cat([out, eye.expand(*out.shape[:-2], self.n_slots, self.n_slots)], -1)
        return out


def ego_groups(joint, group: str) -> tuple[bool, ...]:
    """`JointInput`'s ``rotate`` for ``group``'s critic: its group and the one paired slot by slot (`mask_like`)."""
    own = next(g for g in joint if g.name == group)
    return tuple(g.size == own.size > 1 and (g.name == group or g.mask_like == group or own.mask_like == g.name)
                 for g in joint)


def joint_dim(groups) -> int:
    """F of `JointInput` for env groups (`smaddpg_trl.envs.scenarios.Group`)."""
    return sum(g.size * (g.obs_dim + sum(s * f for _, s, f in g.sets) + g.action_dim) for g in groups)
