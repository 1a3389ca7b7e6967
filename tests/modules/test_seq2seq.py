"""The pointer decoder's constraint, the parallel/sequential consistency of eq. 10, and that MLE learns."""

from __future__ import annotations

import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from smaddpg_trl.modules import PointerSeq2Seq


def batch(B, N, L, n_act, l_act, g, d=8, dl=5):
    obs = torch.randn(B, N, d, generator=g)
    mask = torch.arange(N) < torch.as_tensor(n_act).view(-1, 1)
    lm = torch.randn(B, L, dl, generator=g)
    lm_mask = torch.arange(L) < torch.as_tensor(l_act).view(-1, 1)
    return obs, mask, lm, lm_mask


@settings(max_examples=40, deadline=None)
@given(N=st.integers(1, 10), L=st.integers(1, 10), seed=st.integers(0, 10_000), greedy=st.booleans())
def test_each_target_at_most_once_when_targets_suffice(N, L, seed, greedy):
    g = torch.Generator().manual_seed(seed)
    B = 6
    n_act = torch.randint(1, N + 1, (B,), generator=g)
    l_act = torch.randint(1, L + 1, (B,), generator=g)
    torch.manual_seed(seed)
    net = PointerSeq2Seq(8, 5, hidden=16, heads=2, layers=1)
    obs, mask, lm, lm_mask = batch(B, N, L, n_act, l_act, g)
    acts, lp = net.act(obs, mask, lm, lm_mask, greedy=greedy, generator=g)
    for b in range(B):
        chosen = acts[b, : n_act[b]].tolist()
        assert all(0 <= a < l_act[b] for a in chosen), "only active landmarks"
        if n_act[b] <= l_act[b]:
            assert len(set(chosen)) == len(chosen), "a target at most once when targets suffice"
        else:
            assert set(chosen) == set(range(int(l_act[b]))), "no target left while a UAV is free"
    assert (lp[~mask] == 0).all() and (lp[mask] <= 0).all()


def test_teacher_forced_log_prob_equals_sampling_log_prob():
    g = torch.Generator().manual_seed(0)
    net = PointerSeq2Seq(8, 5, hidden=16, heads=2, layers=1)
    obs, mask, lm, lm_mask = batch(4, 6, 4, [6, 3, 4, 1], [4, 4, 2, 3], g)
    acts, lp = net.act(obs, mask, lm, lm_mask, generator=g)
    torch.testing.assert_close(net.log_prob(obs, mask, lm, lm_mask, acts), lp, rtol=1e-5, atol=1e-5)


def test_padded_slots_do_not_change_the_loss():
    g = torch.Generator().manual_seed(1)
    net = PointerSeq2Seq(8, 5, hidden=16, heads=2, layers=1)
    obs, mask, lm, lm_mask = batch(3, 6, 6, [2, 4, 6], [3, 5, 6], g)
    acts, _ = net.act(obs, mask, lm, lm_mask, generator=g)
    junk = obs.clone()
    junk[~mask] = 1e3 * torch.randn_like(junk[~mask])
    junk_acts = acts.clone()
    junk_acts[~mask] = 0
    torch.testing.assert_close(net.nll(junk, mask, lm, lm_mask, junk_acts), net.nll(obs, mask, lm, lm_mask, acts))


def test_maximum_likelihood_learns_an_assignment_rule():
    """Elite data where agent i must take the landmark nearest to a point it observes: eq. 10 learns it."""
    torch.manual_seed(0)
    g = torch.Generator().manual_seed(0)
    N = L = 4
    net = PointerSeq2Seq(2, 2, hidden=32, heads=2, layers=1)
    opt = torch.optim.Adam(net.parameters(), lr=3e-3)

    def make(n):
        lm = torch.rand(n, L, 2, generator=g)
        perm = torch.argsort(torch.rand(n, N, generator=g), -1)  # the "elite" assignment
        obs = torch.gather(lm, 1, perm.unsqueeze(-1).expand(n, N, 2)) + 0.01 * torch.randn(n, N, 2, generator=g)
        return obs, torch.ones(n, N, dtype=torch.bool), lm, torch.ones(n, L, dtype=torch.bool), perm

    for _ in range(300):
        obs, mask, lm, lm_mask, perm = make(64)
        loss = net.nll(obs, mask, lm, lm_mask, perm)
        opt.zero_grad()
        loss.backward()
        opt.step()
    obs, mask, lm, lm_mask, perm = make(256)
    acts, _ = net.act(obs, mask, lm, lm_mask, greedy=True)
    assert (acts == perm).float().mean().item() > 0.9


def test_shared_targets_when_the_scenario_allows_them():
    torch.manual_seed(0)
    net = PointerSeq2Seq(5, 4, hidden=16, unique=False)
    obs, lm = torch.randn(256, 6, 5), torch.randn(256, 3, 4)
    mask, lm_mask = torch.ones(256, 6, dtype=torch.bool), torch.ones(256, 3, dtype=torch.bool)
    acts, lps = net.act(obs, mask, lm, lm_mask)
    # the first three agents are not forced onto distinct landmarks
    assert (acts[:, :3].sort(-1).values.diff(dim=-1) == 0).any()
    torch.testing.assert_close(net.log_prob(obs, mask, lm, lm_mask, acts), lps)


def test_epsilon_exploration_keeps_the_mask_and_mixes_in_uniform_picks():
    torch.manual_seed(0)
    net = PointerSeq2Seq(5, 4, hidden=16, clip=50.0)
    with torch.no_grad():
        net.q.bias.fill_(0.0)
    obs, lm = torch.randn(2000, 4, 5), torch.randn(2000, 4, 4)
    mask, lm_mask = torch.ones(2000, 4, dtype=torch.bool), torch.ones(2000, 4, dtype=torch.bool)
    greedy, _ = net.act(obs, mask, lm, lm_mask, greedy=True)
    explored, _ = net.act(obs, mask, lm, lm_mask, epsilon=1.0)
    for a in (greedy, explored):
        assert (a.sort(-1).values == torch.arange(4)).all()  # still a permutation
    # with epsilon = 1 the first pick is uniform over the 4 landmarks
    freq = torch.bincount(explored[:, 0], minlength=4).float() / 2000
    assert (freq - 0.25).abs().max() < 0.04
