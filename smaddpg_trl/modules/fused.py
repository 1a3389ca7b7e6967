"""DDPG's losses for a group's networks as batched matmuls: the `fused` and `compiled` backends. TorchRL's `DDPGLoss`
(`make_ddpg_loss`) is the definition and the `torchrl` backend; the tests pin these losses and their gradients to it.
On small per-slot MLPs its cost is overhead (a parameter swap per forward, `vmap`, batch copies). Here the networks
are read as stacked ``[n_slots, out, in]`` weights, the very tensors `DDPGLoss` holds (optimisers, targets,
`CentralSync` and checkpoints see no difference), each layer one ``baddbmm`` over the slots."""

from __future__ import annotations

import copy
import warnings

import torch
import torch.nn.functional as F
from torch import Tensor, nn
from torchrl.objectives import DDPGLoss
from torchrl.objectives.value.functional import td0_return_estimate  # DDPGLoss's own TD(0) target

from .sets import joint_dim


def layers(params) -> list[tuple[Tensor, Tensor]]:
    """The (weight, bias) pairs of a stacked MLP's parameter TensorDict, input layer first."""
    leaves = list(params.items(True, True))
    return list(zip([v for k, v in leaves if k[-1] == "weight"], [v for k, v in leaves if k[-1] == "bias"]))


def linear(x: Tensor, w: Tensor, b: Tensor) -> Tensor:
    """``x`` [n, B, in] through per-slot weights [n, out, in] or one shared [out, in]: [n, B, out]."""
    if w.dim() == 3:
        return torch.baddbmm(b.unsqueeze(-2), x, w.transpose(-1, -2))
    return F.linear(x, w, b)


def mlp(layers: list[tuple[Tensor, Tensor]], x: Tensor, first: Tensor | None = None) -> Tensor:
    """A stacked ReLU MLP on ``x`` [n, B, in] -> [n, B, out]; ``first``: layer 0's pre-activation, if known."""
    for i, (w, b) in enumerate(layers):
        x = first if i == 0 and first is not None else linear(x, w, b)
        if i < len(layers) - 1:
            x = torch.relu(x)
    return x


def masked_mean(x: Tensor, mask: Tensor) -> Tensor:
    """DDPGLoss's masked mean: select, not multiply (a padded slot may hold non-finite values)."""
    return torch.where(mask, x, torch.zeros((), dtype=x.dtype, device=x.device)).sum() / mask.sum().clamp_min(1)


class _Fused:
    """``__call__(batch, reward_scale)`` = ``losses(*inputs(batch), reward, terminated, reward_scale)``, a subclass's
    function of tensors alone (which `compile` hands to ``torch.compile``) on ``loss``'s (weight, bias) lists."""

    _compiled = None

    def __init__(self, loss: DDPGLoss, group: str, reward_key: str, gamma: float):
        self.group, self.reward_key, self.gamma = group, reward_key, float(gamma)
        self.actor, self.critic = layers(loss.actor_network_params), layers(loss.value_network_params)
        self.target_actor = layers(loss.target_actor_network_params)
        self.target_critic = layers(loss.target_value_network_params)

    def compile(self) -> None:
        """Compile ``losses`` (forward and backward) from the next call on, eager if that fails (no C++ compiler); the
        backward saves each ReLU's output as eager does (`compiled.EagerSaves`), not bool masks (slow on CPU)."""
        from .compiled import EagerSaves

        self._compiled = torch.compile(self.losses, dynamic=False, options={"custom_partitioner_fn": EagerSaves()})

    def __call__(self, batch, reward_scale: float = 1.0) -> tuple[Tensor, Tensor]:
        nxt = batch.get("next")
        args = (*self.inputs(batch), nxt.get((self.group, self.reward_key)), nxt.get((self.group, "terminated")),
                float(reward_scale))
        if self._compiled is not None:
            try:
                return self._compiled(*args)
            except Exception as e:  # noqa: BLE001 — a genuine error in the losses raises again from the eager call
                warnings.warn(f"torch.compile of the fused losses failed ({type(e).__name__}: {str(e)[:200]}); "
                              "running them eagerly (algo.backend=fused skips the attempt)", stacklevel=2)
                self._compiled = None
        return self.losses(*args)


class FusedDDPG(_Fused):
    """`make_ddpg_loss`'s DDPGLoss for an actor ``tanh(MLP(obs))`` and a local critic ``MLP([obs, action] * mask)``:
    ``(loss_actor, loss_value)``, the actor's through detached critic parameters. ``W [o, a] = W_o o + W_a a``, and
    ``W_o o`` serves both; o and a are not masked, as a padded slot's Q only meets ``torch.where(mask, ...)``."""

    def inputs(self, batch) -> tuple:
        g, nxt = self.group, batch.get("next")
        return (batch.get((g, "observation")), batch.get((g, "action")), batch.get((g, "mask")),
                nxt.get((g, "observation")), nxt.get((g, "mask")))

    def losses(self, obs, act, mask, obs2, mask2, r, term, reward_scale: float) -> tuple[Tensor, Tensor]:
        obs, act = obs.transpose(0, 1).contiguous(), act.transpose(0, 1).contiguous()  # [n, B, f]: agent dim leads
        mask = mask.transpose(0, 1).unsqueeze(-1)  # [n, B, 1] bool
        d = obs.shape[-1]
        with torch.no_grad():  # the TD(0) target: r + γ (1 − terminated) Q'(o', μ'(o'))
            obs2 = obs2.transpose(0, 1).contiguous()
            m2 = mask2.transpose(0, 1).unsqueeze(-1).to(obs.dtype)
            a2 = torch.tanh(mlp(self.target_actor, obs2))
            q2 = mlp(self.target_critic, torch.cat([obs2, a2], -1) * m2)
            y = td0_return_estimate(self.gamma, q2, r.transpose(0, 1) * reward_scale, term.transpose(0, 1))
        w0, b0 = self.critic[0]
        w_o, w_a = w0[..., :d], w0[..., d:]
        z_o = linear(obs, w_o, b0)  # W_o o + b, shared below
        q = mlp(self.critic, None, first=z_o + linear(act, w_a, torch.zeros_like(b0)))
        loss_value = masked_mean((q - y).pow(2), mask)
        pi = torch.tanh(mlp(self.actor, obs))
        detached = [(w.detach(), b.detach()) for w, b in self.critic]
        q_pi = mlp(detached, None, first=z_o.detach() + linear(pi, w_a.detach(), torch.zeros_like(b0)))
        return masked_mean(-q_pi, mask), loss_value


class FusedSetDDPG(_Fused):
    """The same losses for `SetNet` networks (the deception adversary), the critic's set embedding shared by both."""

    def __init__(self, loss: DDPGLoss, actor, critic, group: str, set_keys: list[str], reward_key: str, gamma: float):
        self.actor_net = actor.module.net  # `_TanhSet(SetNet)` inside the actor's TensorDictModule
        self.critic_net = critic.module[0].module  # the SetNet inside the critic's TensorDictSequential
        target_actor, target_critic = copy.deepcopy(actor), copy.deepcopy(critic)
        loss.target_actor_network_params.to_module(target_actor)  # the copies read the target tensors
        loss.target_value_network_params.to_module(target_critic)
        self.target_actor_net, self.target_critic_net = target_actor.module.net, target_critic.module[0].module
        self.group, self.set_keys, self.reward_key, self.gamma = group, list(set_keys), reward_key, float(gamma)

    def inputs(self, batch) -> tuple:
        g, nxt = self.group, batch.get("next")
        return (batch.get((g, "observation")), tuple(batch.get((g, k)) for k in self.set_keys),
                batch.get((g, "action")), batch.get((g, "mask")), nxt.get((g, "observation")),
                tuple(nxt.get((g, k)) for k in self.set_keys))

    def losses(self, obs, sets, act, mask, obs2, sets2, r, term, reward_scale: float) -> tuple[Tensor, Tensor]:
        with torch.no_grad():
            a2 = torch.tanh(self.target_actor_net(obs2, *sets2))
            q2 = self.target_critic_net(obs2, *sets2, a2).squeeze(-1)
            y = td0_return_estimate(self.gamma, q2, r.squeeze(-1) * reward_scale, term.squeeze(-1))
        e = self.critic_net.embed(obs, *sets)
        q = self.critic_net.head(torch.cat([e, act], -1)).squeeze(-1)
        loss_value = masked_mean((q - y).pow(2), mask)
        pi = torch.tanh(self.actor_net(obs, *sets))
        x = torch.cat([e.detach(), pi], -1)
        for layer in self.critic_net.head:  # through detached parameters, as DDPGLoss's actor loss reads the critic
            x = F.linear(x, layer.weight.detach(), layer.bias.detach()) if isinstance(layer, nn.Linear) else layer(x)
        return masked_mean(-x.squeeze(-1), mask), loss_value


class FusedJointDDPG(_Fused):
    """The same losses for MADDPG's centralised critic (`JointInput` + `MultiAgentMLP`) of a flat group, on the joint
    vector x [B, F]. DDPGLoss runs the critic on n copies of x; here layer 0 reads x once (``W_x x + b``, plus the
    slot's one-hot column for a shared critic). The actor loss's copies differ only in their gradients (slot c's: a_c's
    alone, Lowe et al.'s eq. 5): the value comes from the detached x, and each slot's own action adds
    ``W_c a_c − (W_c a_c).detach()``, zero in value. ``rotate``: slot c's copy P_c x is read through W P_c."""

    def __init__(self, loss: DDPGLoss, group: str, joint: list, reward_key: str, gamma: float, slot_ids: bool,
                 rotate: tuple[bool, ...] | None = None):
        super().__init__(loss, group, reward_key, gamma)
        self.slot_ids = bool(slot_ids)
        self.joint = [(g.name, [k for k, _, _ in g.sets]) for g in joint]
        own = next(g for g in joint if g.name == group)  # a flat group (`ddpg_losses` gives a set group DDPGLoss)
        width = [joint_dim([g]) for g in joint]
        self.F, self.n, self.own = sum(width), own.size, joint.index(own)
        dev = self.critic[0][0].device
        slot = (own.obs_dim + own.action_dim) * torch.arange(own.size).unsqueeze(-1)  # each own slot's offset
        act_idx = (sum(width[: self.own]) + own.obs_dim + slot + torch.arange(own.action_dim)).to(dev)
        # inv[c, m]: the column of layer 0's weights that x[m] meets in slot c's (rotated) copy, W P_c = W[:, inv[c]]
        self.inv = None
        if rotate is not None and any(rotate):
            n, cols, start = own.size, torch.arange(self.F).repeat(own.size, 1), 0
            for g, w, rot in zip(joint, width, rotate):
                if rot:  # copy c's position j holds slot (c + j) mod n: x_c[s + j·per + t] = x[s + slot·per + t]
                    per_g, ar = w // g.size, torch.arange(n)
                    slot = (ar.unsqueeze(-1) + ar) % n
                    cols[:, start : start + w] = (start + slot.unsqueeze(-1) * per_g + torch.arange(per_g)).flatten(1)
                start += w
            self.inv = cols.argsort(-1).to(dev)
        # the columns slot c's own action meets in slot c's copy: [n, a]
        self.own_cols = act_idx if self.inv is None else torch.gather(self.inv, 1, act_idx)

    def _parts(self, td, own: bool = True) -> tuple:
        """Every joint group's (observation, sets, action, mask); without ``own`` this group's action is None."""
        return tuple((td.get((name, "observation")), tuple(td.get((name, k)) for k in sets),
                      td.get((name, "action")) if own or name != self.group else None, td.get((name, "mask")))
                     for name, sets in self.joint)

    def _x(self, parts, own_action: Tensor | None = None) -> Tensor:
        out = []
        for (name, _), (obs, sets, act, mask) in zip(self.joint, parts):
            act = own_action if own_action is not None and name == self.group else act
            m = mask.unsqueeze(-1).to(obs.dtype)
            out.append((torch.cat([obs, *[s.flatten(-2) for s in sets], act], -1) * m).flatten(-2))
        return torch.cat(out, -1)

    def _first(self, layers, x: Tensor) -> Tensor:
        """Layer 0's pre-activation for every slot [n, B, h] ([1, B, h] for one shared critic without ids)."""
        w, b = layers[0]
        wx = w[..., : self.F]
        if self.inv is not None:  # slot c's copy through W P_c: [n, F, h]
            slots = torch.arange(self.n, device=w.device).unsqueeze(-1)
            wt = wx[slots, :, self.inv] if w.dim() == 3 else wx.T[self.inv]
            z = torch.matmul(x, wt) + b.unsqueeze(-2)
        elif w.dim() == 3:
            z = torch.matmul(x, wx.transpose(-1, -2)) + b.unsqueeze(-2)
        else:
            z = F.linear(x, wx, b).unsqueeze(0)
        if self.slot_ids:  # a shared critic: the slot's one-hot index selects a column of the last n
            z = z + w[..., self.F :].transpose(-1, -2).unsqueeze(-2)
        return z

    def inputs(self, batch) -> tuple:
        return self._parts(batch), self._parts(batch.get("next"), own=False)

    def losses(self, parts, parts2, r, term, reward_scale: float) -> tuple[Tensor, Tensor]:
        obs, obs2, own_mask = parts[self.own][0], parts2[self.own][0], parts[self.own][3]
        mask = own_mask.transpose(0, 1).unsqueeze(-1)  # [n, B, 1]
        with torch.no_grad():
            a2 = torch.tanh(mlp(self.target_actor, obs2.transpose(0, 1))).transpose(0, 1)
            q2 = mlp(self.target_critic, None, first=self._first(self.target_critic, self._x(parts2, a2)))
            y = td0_return_estimate(self.gamma, q2, r.transpose(0, 1) * reward_scale, term.transpose(0, 1))
        q = mlp(self.critic, None, first=self._first(self.critic, self._x(parts)))
        loss_value = masked_mean((q - y).pow(2), mask)
        pi = torch.tanh(mlp(self.actor, obs.transpose(0, 1).contiguous())).transpose(0, 1)  # [B, n, a]
        detached = [(w.detach(), b.detach()) for w, b in self.critic]
        w = detached[0][0]  # w_own: layer 0's columns that slot c's own action meets in slot c's copy, [n, h, a]
        if w.dim() == 3:  # per-slot critics: slot c's weights, slot c's columns
            w_own = w[torch.arange(self.n, device=w.device).unsqueeze(-1), :, self.own_cols].transpose(-1, -2)
        else:
            w_own = w[:, self.own_cols].transpose(0, 1)
        own_q = torch.einsum("bna,nha->nbh", pi * own_mask.unsqueeze(-1).to(pi.dtype), w_own)
        first = self._first(detached, self._x(parts, pi.detach())) + (own_q - own_q.detach())
        return masked_mean(-mlp(detached, None, first=first), mask), loss_value


@torch.no_grad()
def soft_update(targets: list[Tensor], sources: list[Tensor], tau: float) -> None:
    """θ' ← (1 − τ) θ' + τ θ for every pair at once (`SoftUpdate`'s rule, one ``_foreach_lerp_``)."""
    torch._foreach_lerp_(targets, sources, tau)


class TorchRLLosses:
    """The `torchrl` backend: `DDPGLoss` itself, the reward scaled in the batch first."""

    def __init__(self, loss: DDPGLoss, group: str, reward_key: str):
        self.loss, self.key = loss, ("next", group, reward_key)

    def __call__(self, batch, reward_scale: float = 1.0) -> tuple[Tensor, Tensor]:
        if reward_scale != 1.0:
            batch.set(self.key, batch.get(self.key) * reward_scale)
        out = self.loss(batch)
        return out["loss_actor"], out["loss_value"]


def ddpg_losses(backend: str, loss: DDPGLoss, actor, critic, spec, joint: list | None, reward_key: str,
                gamma: float, slot_ids: bool = False, rotate: tuple[bool, ...] | None = None):
    """A group's ``(batch, reward_scale) -> (loss_actor, loss_value)``; ``joint``: a centralised critic's groups."""
    g = spec.name
    if backend == "torchrl" or (joint is not None and spec.sets):  # a set group's joint critic: no fused form
        return TorchRLLosses(loss, g, reward_key)
    if joint is not None:
        fused = FusedJointDDPG(loss, g, joint, reward_key, gamma, slot_ids=slot_ids, rotate=rotate)
    elif spec.sets:
        fused = FusedSetDDPG(loss, actor, critic, g, [k for k, _, _ in spec.sets], reward_key, gamma)
    else:
        fused = FusedDDPG(loss, g, reward_key, gamma)
    if backend == "compiled":
        fused.compile()
    return fused
