"""The local DDPG networks: per-slot parameters, masked losses, the eqs. 8–9 hook on their stacks."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from smaddpg_trl.modules import CentralSync
from smaddpg_trl.modules.local import expand_done, make_actor, make_critic, make_ddpg_loss


def batch(n=32, M=5, d=7, seed=0):
    g = torch.Generator().manual_seed(seed)
    mask = torch.rand(n, M, generator=g) < 0.6
    mask[:, 0] = True

    def grp(obs):
        return {"observation": obs * mask.unsqueeze(-1), "mask": mask}

    td = TensorDict({
        "agents": {**grp(torch.randn(n, M, d, generator=g)), "action": torch.rand(n, M, 3, generator=g) * 2 - 1},
        "next": {"agents": {**grp(torch.randn(n, M, d, generator=g)),
                            "reward": torch.randn(n, M, 1, generator=g) * mask.unsqueeze(-1)},
                 "done": torch.zeros(n, 1, dtype=torch.bool), "terminated": torch.zeros(n, 1, dtype=torch.bool)},
    }, batch_size=[n])
    return expand_done(td), mask


def junk(td, mask):
    td = td.clone()
    bad = ~mask
    for key in [("agents", "observation"), ("next", "agents", "observation"), ("agents", "action")]:
        x = td.get(key)
        x[bad] = 1e3 * torch.randn_like(x[bad])
    r = td.get(("next", "agents", "reward"))
    r[bad] = 1e3
    return td


def test_losses_and_gradients_ignore_padded_slots():
    torch.manual_seed(0)
    actor, critic = make_actor(7, 5), make_critic(7, 5)
    loss = make_ddpg_loss(actor, critic, gamma=0.95)
    td, mask = batch()
    out = loss(td)
    grads = torch.autograd.grad(out["loss_actor"] + out["loss_value"], list(loss.parameters()), allow_unused=True)
    out_j = loss(junk(td, mask))
    grads_j = torch.autograd.grad(out_j["loss_actor"] + out_j["loss_value"], list(loss.parameters()),
                                  allow_unused=True)
    torch.testing.assert_close(out_j["loss_actor"], out["loss_actor"])
    torch.testing.assert_close(out_j["loss_value"], out["loss_value"])
    for a, b in zip(grads, grads_j):
        if a is not None:
            torch.testing.assert_close(a, b)


def test_value_loss_is_the_masked_mean_of_td0_errors():
    torch.manual_seed(0)
    actor, critic = make_actor(7, 5), make_critic(7, 5)
    loss = make_ddpg_loss(actor, critic, gamma=0.95)
    td, mask = batch()
    out = loss(td)
    with torch.no_grad():
        q = critic(td.clone())["agents", "state_action_value"].squeeze(-1)
        nxt = td["next"].clone()
        nxt = critic(actor(nxt))  # targets start equal to the online networks
        y = td["next", "agents", "reward"].squeeze(-1) + 0.95 * nxt["agents", "state_action_value"].squeeze(-1)
    ref = ((q - y) ** 2)[mask].mean()
    assert out["loss_value"].item() == pytest.approx(ref.item(), rel=1e-4)


def test_central_sync_acts_on_the_networks_the_loss_trains():
    actor = make_actor(7, 4)
    mlp = actor.module[0]
    loss = make_ddpg_loss(actor, make_critic(7, 4), gamma=0.95)
    sync = CentralSync(mlp.params, tau=1.0)
    w0 = mlp.params.clone()
    sync()  # τ = 1: θ_N <- θ_i in turn, θ_i <- θ_N = θ_i: agents keep theirs, the centre takes agent 3's
    for key, c in sync.central.items(True, True):
        torch.testing.assert_close(c, w0.get(key)[3])
    sync.spawn(torch.tensor([True, False, False, False]))
    key = next(iter(mlp.params.keys(True, True)))
    torch.testing.assert_close(mlp.params.get(key)[0], mlp.params.get(key)[3])
    # the loss trains the very same tensors: it sees the spawned parameters too
    in_loss = loss.actor_network_params.get(("module", "0", "params") + (key if isinstance(key, tuple) else (key,)))
    torch.testing.assert_close(in_loss[0], mlp.params.get(key)[3])


def test_joint_critic_moves_each_agent_by_its_own_q_only():
    """MADDPG's actor gradient (Lowe et al., eq. 5): agent i's action is moved by ∇_{a_i} Q_i, not by the other
    agents' Q_j — the joint input carries, in slot j's copy, only a_j's gradient; its values are unchanged."""
    from smaddpg_trl.modules.sets import JointInput

    torch.manual_seed(0)
    B, n, d, a = 5, 3, 4, 2
    obs, act = torch.randn(B, n, d), torch.randn(B, n, a, requires_grad=True)
    other_obs, other_act = torch.randn(B, 1, 6), torch.randn(B, 1, 3)
    mask, omask = torch.tensor([True, True, False]).expand(B, n), torch.ones(B, 1, dtype=torch.bool)
    inp = JointInput([0, 0], n, slot_ids=True, own=0)
    out = inp(obs, act, mask, other_obs, other_act, omask)
    plain = torch.cat([(torch.cat([obs, act], -1) * mask.unsqueeze(-1)).flatten(-2),
                       torch.cat([other_obs, other_act], -1).flatten(-2)], -1)
    torch.testing.assert_close(out[..., :-n], plain.unsqueeze(1).expand(B, n, -1))  # same values in every copy
    q = (out * torch.randn(n, out.shape[-1])).sum(-1)  # a linear Q_c per slot copy
    for c in range(n):
        g = torch.autograd.grad(q[:, c].sum(), act, retain_graph=True)[0]
        assert (g[:, [j for j in range(n) if j != c]] == 0).all()  # Q_c never moves another slot's action
        assert (g[:, c].abs().sum() > 0) == bool(mask[0, c])  # and moves its own (an active slot's)


def test_joint_critic_ego_layout_puts_each_slot_first():
    """The agent-centric layout (`MADDPGConfig.ego_critic`): slot c's copy lists its group's slots c, c + 1, … and
    the paired group's (the per-listener speaker's) the same way; a group of another size keeps its order; values
    are the plain layout's, permuted, and Q_c still moves a_c alone."""
    from smaddpg_trl.envs.scenarios.base import Group
    from smaddpg_trl.modules.sets import JointInput, ego_groups

    torch.manual_seed(0)
    B, n, d, a = 5, 3, 4, 2
    joint = [Group("agents", n, d, action_dim=a), Group("adversary", 1, 6),
             Group("speaker", n, 2, action_dim=1, mobile=False, mask_like="agents")]
    assert ego_groups(joint, "agents") == (True, False, True)
    assert ego_groups(joint, "speaker") == (True, False, True)
    assert ego_groups(joint, "adversary") == (False, False, False)  # one slot: nothing to rotate
    obs, act = torch.randn(B, n, d), torch.randn(B, n, a, requires_grad=True)
    adv_obs, adv_act = torch.randn(B, 1, 6), torch.randn(B, 1, 3)
    sp_obs, sp_act = torch.randn(B, n, 2), torch.randn(B, n, 1)
    mask = torch.ones(B, n, dtype=torch.bool)
    inp = JointInput([0, 0, 0], n, own=0, rotate=ego_groups(joint, "agents"))
    out = inp(obs, act, mask, adv_obs, adv_act, torch.ones(B, 1, dtype=torch.bool), sp_obs, sp_act, mask)
    own, sp = torch.cat([obs, act], -1), torch.cat([sp_obs, sp_act], -1)
    for c in range(n):
        order = [(c + j) % n for j in range(n)]
        want = torch.cat([own[:, order].flatten(1), torch.cat([adv_obs, adv_act], -1).flatten(1),
                          sp[:, order].flatten(1)], -1)
        torch.testing.assert_close(out[:, c], want)
    assert out[:, 1, : d + a].equal(own[:, 1])  # slot 1's own inputs come first in its copy
    q = (out * torch.randn(out.shape[-1])).sum(-1)  # one shared linear Q, as a shared critic
    for c in range(n):
        g = torch.autograd.grad(q[:, c].sum(), act, retain_graph=True)[0]
        assert (g[:, [j for j in range(n) if j != c]] == 0).all() and g[:, c].abs().sum() > 0
