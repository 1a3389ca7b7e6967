"""The fused losses are TorchRL's DDPGLoss in batched matmuls: same losses, same gradients, same targets. DDPGLoss is
the reference; the compiled cases (the speed machinery) are marked ``speed``."""

from __future__ import annotations

import pytest
import torch
from torchrl.objectives import SoftUpdate

from smaddpg_trl.modules.fused import FusedDDPG, soft_update
from smaddpg_trl.modules.local import make_actor, make_critic, make_ddpg_loss

from .test_local import batch


def _loss(seed=0, d=7, M=5, depth=2, share=False):
    torch.manual_seed(seed)
    loss = make_ddpg_loss(make_actor(d, M, depth=depth, share_params=share),
                          make_critic(d, M, depth=depth, share_params=share), gamma=0.95)
    with torch.no_grad():  # targets unlike the online networks, so the TD target's path is exercised
        for p in list(loss.target_actor_network_params.values(True, True)) + list(
                loss.target_value_network_params.values(True, True)):
            p.add_(0.1 * torch.randn_like(p))
    return loss


SPEED = pytest.mark.speed
# every eager combination, and the compiled losses (`FusedDDPG.compile`, Inductor) once: the same numbers
CASES = [(d, sc, sh, False) for d in (1, 2) for sc in (1.0, 0.1) for sh in (False, True)] + [
    pytest.param(2, 0.1, False, True, marks=SPEED)]


@pytest.mark.parametrize("depth,scale,share,compiled", CASES)
def test_fused_losses_and_gradients_match_ddpg_loss(depth, scale, share, compiled):
    loss = _loss(depth=depth, share=share)
    td, mask = batch(n=256)
    term = td.get(("next", "agents", "terminated")).clone()
    term[::3] = True  # some transitions end the episode
    td.set(("next", "agents", "terminated"), term)
    params = list(loss.actor_network_params.values(True, True)) + list(loss.value_network_params.values(True, True))
    ref_td = td.clone()
    ref_td.set(("next", "agents", "reward"), ref_td.get(("next", "agents", "reward")) * scale)
    ref = loss(ref_td)
    g_ref = torch.autograd.grad(ref["loss_actor"] + ref["loss_value"], params)
    fused = FusedDDPG(loss, "agents", "reward", 0.95)
    if compiled:
        fused.compile()
    actor, value = fused(td.clone(), reward_scale=scale)
    g = torch.autograd.grad(actor + value, params)
    torch.testing.assert_close(actor, ref["loss_actor"], atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(value, ref["loss_value"], atol=1e-5, rtol=1e-5)
    assert value > 0.01 and actor.abs() > 1e-3  # not two zeros agreeing
    for a, b in zip(g, g_ref):
        torch.testing.assert_close(a, b, atol=1e-5, rtol=1e-5)
        assert b.abs().sum() > 0
    if compiled:  # it reads the live tensors, not a copy taken when it compiled: an optimiser step moves it too
        with torch.no_grad():
            for p in params:
                p.add_(0.05 * torch.randn_like(p))
        ref_td.set(("next", "agents", "reward"), td.get(("next", "agents", "reward")) * scale)
        torch.testing.assert_close(fused(td.clone(), reward_scale=scale)[1], loss(ref_td)["loss_value"], atol=1e-5,
                                   rtol=1e-5)
    # the actor's gradient reaches the actor only, the value loss's the critic only (as DDPGLoss's)
    n_actor = len(list(loss.actor_network_params.values(True, True)))
    g_actor = torch.autograd.grad(FusedDDPG(loss, "agents", "reward", 0.95)(td.clone())[0], params,
                                  allow_unused=True)
    assert all(x is None or not x.any() for x in g_actor[n_actor:])


def test_foreach_soft_update_is_soft_update():
    a, b = _loss(seed=1), _loss(seed=1)
    up = SoftUpdate(a, tau=0.01)
    SoftUpdate(b, tau=0.01)  # (its construction copies the sources into the targets, as DDPGLoss made them)
    nets = ("actor_network_params", "value_network_params")
    targets = [getattr(b, f"target_{n}").get(k) for n in nets for k in getattr(b, n).keys(True, True)]
    sources = [v for n in nets for v in getattr(b, n).values(True, True)]
    for step in range(3):  # the online networks move between the soft updates
        for lo in (a, b):
            with torch.no_grad():
                for i, p in enumerate(lo.actor_network_params.values(True, True)):
                    p.add_(0.01 * (i + step + 1))
        up.step()
        soft_update(targets, sources, 0.01)
    moved = 0.0
    for n in nets:
        for k, v in getattr(a, f"target_{n}").items(True, True):
            torch.testing.assert_close(getattr(b, f"target_{n}").get(k), v, atol=1e-7, rtol=0)
            moved += (v - getattr(a, n).get(k)).abs().sum().item()
    assert moved > 0  # the targets lag their sources: the rule did something to compare


def _naive_setnet(net, obs, *rest):
    """`SetNet.forward` by its definition: the full pair tensor, masked by multiplication, mean- and max-pooled."""
    from smaddpg_trl.modules.sets import _pool

    sets, extra = rest[: net.n_sets], list(rest[net.n_sets :])
    codes = [phi(s) for phi, s in zip(net.phi, sets)]
    for (i, j), pair, mix in zip(net.relate, net.pair, net.mix):
        a, b = sets[i], sets[j]
        h = torch.relu(pair(b[..., :-1]).unsqueeze(-3) - (a[..., :3] @ pair.weight[:, :3].T).unsqueeze(-2))
        codes[i] = mix(torch.cat([codes[i], _pool(h, b[..., -1:].unsqueeze(-3))], -1))
    return net.head(torch.cat([obs] + [_pool(h, s[..., -1:]) for h, s in zip(codes, sets)] + extra, -1))


def test_set_net_pair_pooling_is_the_full_pair_tensors():
    from smaddpg_trl.modules.sets import SetNet

    torch.manual_seed(0)
    net = SetNet(5, [7, 4], 3, relate=((1, 0),))
    B = 64
    sets = [torch.randn(B, 6, 7), torch.randn(B, 4, 4)]
    for s, p in zip(sets, (0.6, 0.8)):
        s[..., -1] = (torch.rand(B, s.shape[1]) < p).float()
    sets[0][:3, :, -1] = 0  # some observers see an empty set
    obs = torch.randn(B, 5)
    ref = _naive_setnet(net, obs, *sets)
    out = net(obs, *sets)
    torch.testing.assert_close(out, ref, atol=1e-6, rtol=1e-5)
    g = torch.autograd.grad(out.square().sum(), list(net.parameters()))
    g_ref = torch.autograd.grad(ref.square().sum(), list(net.parameters()))
    for a, b in zip(g, g_ref):
        assert a.isfinite().all()
        torch.testing.assert_close(a, b, atol=1e-5, rtol=1e-4)


def test_fused_losses_ignore_junk_in_padded_slots():
    from .test_local import junk

    loss = _loss()
    td, mask = batch(n=128)
    params = list(loss.actor_network_params.values(True, True)) + list(loss.value_network_params.values(True, True))
    ref = loss(td)
    g_ref = torch.autograd.grad(ref["loss_actor"] + ref["loss_value"], params)
    actor, value = FusedDDPG(loss, "agents", "reward", 0.95)(junk(td, mask))
    torch.testing.assert_close(actor, ref["loss_actor"], atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(value, ref["loss_value"], atol=1e-5, rtol=1e-5)
    for a, b in zip(torch.autograd.grad(actor + value, params), g_ref):
        torch.testing.assert_close(a, b, atol=1e-5, rtol=1e-5)


@pytest.mark.parametrize("compiled", [False, pytest.param(True, marks=SPEED)])
def test_fused_set_losses_and_gradients_match_ddpg_loss(compiled):
    from tensordict import TensorDict

    from smaddpg_trl.modules.fused import FusedSetDDPG
    from smaddpg_trl.modules.local import expand_done

    torch.manual_seed(0)
    sets, relate = (("uav_set", 6, 7), ("landmark_set", 4, 4)), (("landmark_set", "uav_set"),)
    kw = dict(group="adversary", sets=sets, relate=relate)
    actor, critic = make_actor(5, 1, **kw), make_critic(5, 1, **kw)
    loss = make_ddpg_loss(actor, critic, gamma=0.95, group="adversary")
    with torch.no_grad():
        for p in list(loss.target_actor_network_params.values(True, True)) + list(
                loss.target_value_network_params.values(True, True)):
            p.add_(0.1 * torch.randn_like(p))
    B = 256

    def obs():
        out = {"observation": torch.randn(B, 1, 5)}
        for k, n, f in sets:
            x = torch.randn(B, 1, n, f)
            x[..., -1] = (torch.rand(B, 1, n) < 0.7).float()
            out[k] = x
        return out

    mask = torch.rand(B, 1) < 0.9
    term = torch.zeros(B, 1, dtype=torch.bool)
    term[::4] = True
    td = expand_done(TensorDict({
        "adversary": {**obs(), "action": torch.rand(B, 1, 3) * 2 - 1, "mask": mask},
        "next": {"adversary": {**obs(), "mask": mask, "reward": torch.randn(B, 1, 1)}, "done": term.clone(),
                 "terminated": term},
    }, batch_size=[B]), "adversary")
    params = list(loss.actor_network_params.values(True, True)) + list(loss.value_network_params.values(True, True))
    fused = FusedSetDDPG(loss, actor, critic, "adversary", [k for k, _, _ in sets], "reward", 0.95)
    if compiled:
        fused.compile()
    ref = loss(td.clone())
    g_ref = torch.autograd.grad(ref["loss_actor"] + ref["loss_value"], params)
    a, v = fused(td.clone())
    g = torch.autograd.grad(a + v, params)
    torch.testing.assert_close(a, ref["loss_actor"], atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(v, ref["loss_value"], atol=1e-5, rtol=1e-5)
    assert v > 0.01
    for x, y in zip(g, g_ref):
        torch.testing.assert_close(x, y, atol=1e-5, rtol=1e-5)
    # the target copies read the loss's own target tensors: a soft update moves them too
    SoftUpdate(loss, tau=0.5).step()
    a2, v2 = fused(td.clone())
    ref2 = loss(td.clone())
    torch.testing.assert_close(v2, ref2["loss_value"], atol=1e-5, rtol=1e-5)
    assert not torch.allclose(v2, v)


@pytest.mark.parametrize("share,ego,compiled", [(True, False, False), (True, True, False), (False, False, False),
                                                (False, True, False), pytest.param(True, True, True, marks=SPEED)])
def test_fused_joint_losses_and_gradients_match_ddpg_loss(share, ego, compiled):
    """MADDPG's joint critic (listeners + a speaker with sets + a per-listener channel group, as a scenario's
    groups): the fused first layer and the own-action gradient trick give DDPGLoss's numbers on JointInput's
    materialised per-slot copies — in the agent-centric layout too (``ego``: the copies' slots rotated, the fused
    path's weights column-permuted instead)."""
    from tensordict import TensorDict

    from smaddpg_trl.envs.scenarios.base import Group
    from smaddpg_trl.modules.fused import FusedJointDDPG

    torch.manual_seed(0)
    B, n, d = 128, 4, 6
    joint = [Group("agents", n, d), Group("speaker", 1, 5, action_dim=2, sets=(("seen", 3, 4),)),
             Group("channel", n, 3, action_dim=2, mobile=False, mask_like="agents")]
    ids = share and n > 1
    actor = make_actor(d, n, share_params=share)
    critic = make_critic(d, n, share_params=share, joint=joint, ego=ego)
    from smaddpg_trl.modules.sets import ego_groups

    rotate = ego_groups(joint, "agents") if ego else None
    assert rotate in (None, (True, False, True))
    loss = make_ddpg_loss(actor, critic, gamma=0.95)
    with torch.no_grad():
        for p in list(loss.target_actor_network_params.values(True, True)) + list(
                loss.target_value_network_params.values(True, True)):
            p.add_(0.1 * torch.randn_like(p))
    mask = torch.rand(B, n) < 0.7
    mask[:, 0] = True

    def groups():
        return {"agents": {"observation": torch.randn(B, n, d), "mask": mask},
                "speaker": {"observation": torch.randn(B, 1, 5), "seen": torch.randn(B, 1, 3, 4),
                            "mask": torch.ones(B, 1, dtype=torch.bool)},
                "channel": {"observation": torch.randn(B, n, 3), "mask": mask}}

    now, nxt = groups(), groups()
    now["agents"]["action"] = torch.rand(B, n, 3) * 2 - 1
    now["speaker"]["action"] = torch.rand(B, 1, 2) * 2 - 1
    now["channel"]["action"] = torch.rand(B, n, 2) * 2 - 1
    nxt["speaker"]["action"] = torch.rand(B, 1, 2) * 2 - 1  # the peer's target action, as GroupLearner writes it
    nxt["channel"]["action"] = torch.rand(B, n, 2) * 2 - 1
    nxt["agents"]["reward"] = torch.randn(B, n, 1)
    term = torch.zeros(B, 1, dtype=torch.bool)
    term[::5] = True
    td = TensorDict({**now, "next": {**nxt, "done": term.clone(), "terminated": term}}, batch_size=[B])
    from smaddpg_trl.modules.local import expand_done

    td = expand_done(td)
    params = list(loss.actor_network_params.values(True, True)) + list(loss.value_network_params.values(True, True))
    ref = loss(td.clone())
    g_ref = torch.autograd.grad(ref["loss_actor"] + ref["loss_value"], params)
    fused = FusedJointDDPG(loss, "agents", joint, "reward", 0.95, slot_ids=ids, rotate=rotate)
    if compiled:
        fused.compile()
    a, v = fused(td.clone())
    torch.testing.assert_close(a, ref["loss_actor"], atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(v, ref["loss_value"], atol=1e-5, rtol=1e-5)
    assert v > 0.01 and a.abs() > 1e-3
    for x, y in zip(torch.autograd.grad(a + v, params), g_ref):
        torch.testing.assert_close(x, y, atol=1e-5, rtol=1e-5)
        assert y.abs().sum() > 0


@SPEED
def test_a_failed_compile_falls_back_to_the_eager_losses(monkeypatch):
    def broken(*args):
        raise RuntimeError("no C++ compiler")

    monkeypatch.setattr(torch, "compile", lambda fn, **kw: broken)
    loss = _loss()
    td, _ = batch(n=64)
    fused = FusedDDPG(loss, "agents", "reward", 0.95)
    fused.compile()
    with pytest.warns(UserWarning, match="torch.compile of the fused losses failed .*no C\\+\\+ compiler"):
        a, v = fused(td.clone())
    ref_a, ref_v = FusedDDPG(loss, "agents", "reward", 0.95)(td.clone())
    assert torch.equal(a, ref_a) and torch.equal(v, ref_v)
    assert fused._compiled is None  # tried once, not at every update


def test_the_torchrl_backend_is_ddpg_loss_and_a_set_groups_joint_critic_falls_back_to_it():
    """`ddpg_losses`: ``torchrl`` is DDPGLoss itself, on the reward scaled in the batch; ``fused`` a group's fused
    form; a centralised critic of a set group has none and runs DDPGLoss whatever the backend."""
    from smaddpg_trl.envs.scenarios.base import Group
    from smaddpg_trl.modules.fused import TorchRLLosses, ddpg_losses

    loss = _loss()
    td, _ = batch(n=64)
    flat = Group("agents", 5, 7)
    ref = loss(td.clone().set(("next", "agents", "reward"), td.get(("next", "agents", "reward")) * 0.1))
    a, v = ddpg_losses("torchrl", loss, None, None, flat, None, "reward", 0.95)(td.clone(), 0.1)
    assert torch.equal(a, ref["loss_actor"]) and torch.equal(v, ref["loss_value"]) and v > 0
    assert type(ddpg_losses("fused", loss, None, None, flat, None, "reward", 0.95)) is FusedDDPG
    sets = Group("adversary", 1, 5, sets=(("uav_set", 6, 7),))
    assert type(ddpg_losses("compiled", loss, None, None, sets, [flat, sets], "reward", 0.95)) is TorchRLLosses
