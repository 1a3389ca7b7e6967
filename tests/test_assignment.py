"""The assignment diagnostics: the Hungarian optimum against brute force, the reference assignments."""

from __future__ import annotations

import itertools

import pytest
import torch

from smaddpg_trl import assignment as asg


def _layout(B=5, M=4, L=4, seed=0):
    g = torch.Generator().manual_seed(seed)
    return torch.rand(B, M, 3, generator=g) * 100, torch.rand(B, L, 3, generator=g) * 100


def test_optimum_is_the_brute_force_minimum_with_inactive_slots():
    uav, lm = _layout()
    um = torch.tensor([[True] * 4, [True, True, True, False], [True] * 4, [True, False, False, False], [True] * 4])
    lmm = um.clone()
    opt = asg.hungarian(uav, um, lm, lmm)[1]
    for b in range(5):
        n = int(um[b].sum())
        d = torch.cdist(uav[b, :n].double(), lm[b, :n].double())
        best = min(sum(d[i, p[i]].item() for i in range(n)) for p in itertools.permutations(range(n)))
        assert opt[b].item() == pytest.approx(best, rel=1e-9)


def test_ratio_is_one_for_the_optimum_and_worse_for_others():
    uav, lm = _layout(B=50, M=5, L=5, seed=1)
    m = torch.ones(50, 5, dtype=torch.bool)
    opt = asg.hungarian(uav, m, lm, m)[1]
    # the optimal permutation by brute force scores exactly 1
    best = torch.stack([torch.tensor(min(itertools.permutations(range(5)), key=lambda p: sum(
        torch.dist(uav[b, i], lm[b, p[i]]).item() for i in range(5)))) for b in range(50)])
    torch.testing.assert_close(asg.ratio(uav, m, lm, m, best, optimum=opt), torch.ones(50, dtype=torch.float64))
    rnd = asg.random_assignment(m, m, torch.Generator().manual_seed(0))
    assert (rnd.sort(-1).values == torch.arange(5)).all()  # a permutation
    near = asg.greedy_nearest(uav, m, lm, m)
    assert (near.sort(-1).values == torch.arange(5)).all()
    r_rand, r_near = asg.ratio(uav, m, lm, m, rnd, opt), asg.ratio(uav, m, lm, m, near, opt)
    assert (r_rand >= 1 - 1e-9).all() and (r_near >= 1 - 1e-9).all()
    assert r_near.mean() < r_rand.mean()  # nearest-free is a better reference than chance


def test_greedy_nearest_takes_the_nearest_free_target_in_order():
    uav = torch.tensor([[[0.0, 0, 0], [1.0, 0, 0]]])
    lm = torch.tensor([[[0.9, 0, 0], [10.0, 0, 0]]])
    m = torch.ones(1, 2, dtype=torch.bool)
    assert asg.greedy_nearest(uav, m, lm, m).tolist() == [[0, 1]]  # UAV 0 takes landmark 0 first


def test_straight_line_is_the_mean_distance_to_each_targets_arrival_radius():
    uav = torch.tensor([[[0.0, 0.0, 0.0], [30.0, 0.0, 0.0], [0.0, 0.0, 0.0]]])
    lm = torch.tensor([[[0.0, 40.0, 0.0], [30.0, 5.0, 0.0], [9.0, 9.0, 9.0]]])
    mask = torch.tensor([[True, True, False]])
    # UAV 0 → target 0: 40 m − 10 m; UAV 1 → target 1: 5 m, inside the radius (0); UAV 2 inactive
    d = asg.straight_line(uav, mask, lm, torch.ones(1, 3, dtype=torch.bool), torch.tensor([[0, 1, 2]]), 10.0)
    assert d.tolist() == pytest.approx([15.0])
