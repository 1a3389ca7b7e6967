"""The local DDPG networks on TorchRL (paper §4.1): per-slot actors μ(o_i; θ_i^μ) and critics Q(o_i, a_i; θ_i^Q),
`MultiAgentMLP`s (per-slot parameters stacked along a leading agent dim) or a `SetNet` for a set group, and
`make_ddpg_loss`, TorchRL's `DDPGLoss` (TD(0)) masked by the group's mask."""

from __future__ import annotations

import torch
from tensordict.nn import TensorDictModule, TensorDictSequential
from torch import nn
from torchrl.modules import MultiAgentMLP
from torchrl.objectives import DDPGLoss, ValueEstimators

from .sets import JointInput, SetNet, ego_groups, joint_dim


def obs_keys(group: str, sets: tuple) -> list:
    """A group's observation keys: ``(group, "observation")``, then its set keys (`Group.sets`)."""
    return [(group, "observation")] + [(group, k) for k, _, _ in sets]


def _set_net(obs_dim: int, out_dim: int, sets: tuple, relate: tuple, **kw) -> SetNet:
    idx = {k: i for i, (k, _, _) in enumerate(sets)}  # `Group.relate`'s key pairs as indices into `Group.sets`
    return SetNet(obs_dim, [f for _, _, f in sets], out_dim, relate=tuple((idx[a], idx[b]) for a, b in relate), **kw)


def _slot_mlp(n_in: int, n_out: int, n_slots: int, share_params: bool, depth: int, hidden: int, device):
    return MultiAgentMLP(n_agent_inputs=n_in, n_agent_outputs=n_out, n_agents=n_slots, centralized=False,
                         share_params=share_params, depth=depth, num_cells=hidden, activation_class=nn.ReLU,
                         device=device)


class _TanhSet(nn.Module):
    """A `SetNet` actor squashed to [-1, 1] (multi-input, so not an `nn.Sequential`)."""

    def __init__(self, net: SetNet):
        super().__init__()
        self.net = net

    def forward(self, *x):
        return torch.tanh(self.net(*x))


class _MaskedInput(nn.Module):
    """Critic input [obs, action] with padded agent slots zeroed (they may hold anything)."""

    def forward(self, obs, action, mask):
        return torch.cat([obs, action], -1) * mask.unsqueeze(-1).to(obs.dtype)


def make_actor(obs_dim: int, n_slots: int, *, action_dim: int = 3, hidden: int = 64, depth: int = 2,
               share_params: bool = False, group: str = "agents", sets: tuple = (), relate: tuple = (),
               device="cpu") -> TensorDictModule:
    """μ: ``(group, "observation")`` -> ``(group, "action")`` in [-1, 1], one network per slot; with ``sets``
    (`Group.sets`) a `SetNet` shared by the group's slots."""
    out = [(group, "action")]
    if sets:
        net = _set_net(obs_dim, action_dim, sets, relate, hidden=hidden, depth=depth).to(device)
        return TensorDictModule(_TanhSet(net), in_keys=obs_keys(group, sets), out_keys=out)
    mlp = _slot_mlp(obs_dim, action_dim, n_slots, share_params, depth, hidden, device)
    return TensorDictModule(nn.Sequential(mlp, nn.Tanh()), in_keys=[(group, "observation")], out_keys=out)


def make_critic(obs_dim: int, n_slots: int, *, action_dim: int = 3, hidden: int = 64, depth: int = 2,
                share_params: bool = False, group: str = "agents", sets: tuple = (), relate: tuple = (),
                joint: list | None = None, ego: bool = False, device="cpu") -> TensorDictSequential:
    """Q: (observation, action) -> ``(group, "state_action_value")``. ``joint`` (MADDPG): the `Group`s whose every
    slot the critic reads (`JointInput`; ``ego``: its agent-centric ``rotate``); ``sets``: a `SetNet` critic."""
    out = [(group, "state_action_value")]
    if sets and not joint:
        net = _set_net(obs_dim, 1, sets, relate, extra_dim=action_dim, hidden=hidden, depth=depth).to(device)
        return TensorDictSequential(TensorDictModule(net, in_keys=obs_keys(group, sets) + [(group, "action")],
                                                     out_keys=out))
    if joint:
        keys = [k for g in joint for k in obs_keys(g.name, g.sets) + [(g.name, "action"), (g.name, "mask")]]
        ids = share_params and n_slots > 1
        own = next(k for k, g in enumerate(joint) if g.name == group)
        rotate = ego_groups(joint, group) if ego else None
        inp = JointInput([len(g.sets) for g in joint], n_slots, slot_ids=ids, own=own, rotate=rotate)
        width = joint_dim(joint) + (n_slots if ids else 0)
    else:
        keys = [(group, "observation"), (group, "action"), (group, "mask")]
        inp, width = _MaskedInput(), obs_dim + action_dim
    mlp = _slot_mlp(width, 1, n_slots, share_params, depth, hidden, device)
    return TensorDictSequential(TensorDictModule(inp, in_keys=keys, out_keys=[(group, "_critic_in")]),
                                TensorDictModule(mlp, in_keys=[(group, "_critic_in")], out_keys=out))


def make_ddpg_loss(actor: TensorDictModule, critic: TensorDictSequential, *, gamma: float,
                   group: str = "agents", reward_key: str = "reward") -> DDPGLoss:
    """TorchRL's DDPGLoss on a group, masked by its ``mask``; done flags at the reward's shape (`expand_done`)."""
    loss = DDPGLoss(actor_network=actor, value_network=critic, delay_actor=True, delay_value=True, loss_function="l2")
    loss.set_keys(state_action_value=(group, "state_action_value"), reward=(group, reward_key),
                  done=(group, "done"), terminated=(group, "terminated"))
    loss.make_value_estimator(ValueEstimators.TD0, gamma=gamma)
    loss.loss_mask_key = (group, "mask")
    loss._has_update_associated.update(dict.fromkeys(loss._has_update_associated, True))  # targets: `soft_update`
    return loss


def expand_done(td, group: str = "agents"):
    """Copy the root done / terminated of ``"next"`` to the group's shape [*, n, 1] (in place)."""
    nxt = td.get("next")
    n = nxt.get((group, "mask")).shape[-1]
    for k in ("done", "terminated"):
        v = nxt.get(k)
        nxt.set((group, k), v.unsqueeze(-2).expand(*v.shape[:-1], n, 1))
    return td
