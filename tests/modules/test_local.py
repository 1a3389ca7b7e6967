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


@pytest.mark.parametrize("centralised", [False, True])
def test_losses_and_gradients_ignore_padded_slots(centralised):
    torch.manual_seed(0)
    actor, critic = make_actor(7, 5), make_critic(7, 5, centralised=centralised)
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
