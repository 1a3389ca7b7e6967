"""The elite memory keeps the top-K per scale; relative ranking compares like with like."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from smaddpg_trl.buffers import EliteEpisodeBuffer, rank_values


def episodes(values, scales, M=12):
    E = len(values)
    return TensorDict({"rank": torch.tensor(values, dtype=torch.float32),
                       "n_agents": torch.tensor(scales),
                       "target": torch.arange(E).view(E, 1).expand(E, M).clone()}, batch_size=[E])


def test_keeps_top_k_per_scale():
    buf = EliteEpisodeBuffer(capacity=3)
    buf.extend(episodes([1, 5, 2, 9, 3, 7], [6, 6, 6, 12, 12, 6]))
    buf.extend(episodes([4, 0, 8], [6, 12, 12]))
    assert sorted(buf.entries(6)["rank"].tolist()) == [4.0, 5.0, 7.0]
    assert sorted(buf.entries(12)["rank"].tolist()) == [3.0, 8.0, 9.0]  # 0 < 3 never enters a full top-3
    s = buf.sample(16, n_agents=6)
    assert set(s["rank"].tolist()) <= {4.0, 5.0, 7.0} and (s["n_agents"] == 6).all()


def test_state_dict_round_trip():
    buf = EliteEpisodeBuffer(capacity=2)
    buf.extend(episodes([1, 5, 2], [6, 6, 12]))
    other = EliteEpisodeBuffer(capacity=1)
    other.load_state_dict(buf.state_dict())
    assert sorted(other.entries(6)["rank"].tolist()) == [1.0, 5.0] and other.entries(12)["rank"].tolist() == [2.0]


def test_relative_rank_removes_the_start_state_baseline():
    # two start states: an easy one (returns ~100) and a hard one (~10); K = 3 rollouts each
    r = torch.tensor([100.0, 101.0, 99.0, 10.0, 14.0, 9.0])
    g = torch.tensor([0, 0, 0, 1, 1, 1])
    rel = rank_values(r, "relative", g)
    assert rel.tolist() == pytest.approx([0.0, 1.0, -1.0, -1.0, 3.0, -2.0])
    assert rel.argmax().item() == 4  # the best assignment of the hard state wins, not an easy layout
    assert rank_values(r).argmax().item() == 1
    with pytest.raises(ValueError, match="mode must be 'raw' or 'relative'"):
        rank_values(r, "best")


def test_per_slot_weights_on_a_hand_made_group():
    from smaddpg_trl.buffers.elite import slot_weights

    # one start state, K = 3 rollouts, 2 slots (slot 2 inactive): slot 0's returns 3, 1, 2 (mean 2),
    # slot 1's 0, 0, 6 (mean 2)
    v = torch.tensor([[3.0, 0.0, 9.0], [1.0, 0.0, 9.0], [2.0, 6.0, 9.0]])
    mask = torch.tensor([[True, True, False]] * 3)
    w = slot_weights(v, mask, torch.zeros(3, dtype=torch.long))
    # advantages [[1, -2], [-1, -2], [0, 4]]: mean |A| over the 6 active slots = 10 / 6
    scale = 10.0 / 6.0
    torch.testing.assert_close(w, torch.tensor([[1 / scale, 0, 0], [0, 0, 0], [0, 4 / scale, 0]]))
    # causal credit (one-to-one targets): pick i also answers for the slots after it: A_0 + A_1, A_1
    wc = slot_weights(v, mask, torch.zeros(3, dtype=torch.long), causal=True)
    # credits [[-1, -2], [-3, -2], [4, 4]]: mean |credit| = 16 / 6
    torch.testing.assert_close(wc, torch.tensor([[0, 0, 0], [0, 0, 0], [4.0, 4.0, 0]]) * 6 / 16)
    # two start states are never compared with each other
    v2 = torch.cat([v, v + 100.0])
    w2 = slot_weights(v2, torch.cat([mask, mask]), torch.tensor([0, 0, 0, 1, 1, 1]))
    torch.testing.assert_close(w2[:3], w2[3:])


def test_recent_memory_refreshes_and_keeps_its_cursor():
    buf = EliteEpisodeBuffer(capacity=3, mode="recent")
    buf.extend(episodes([9, 8, 7], [6, 6, 6]))
    buf.extend(episodes([1, 2], [6, 6]))  # the best-ever 9 and 8 age out: the memory is the latest 3
    assert sorted(buf.entries(6)["rank"].tolist()) == [1.0, 2.0, 7.0]
    other = EliteEpisodeBuffer(capacity=3, mode="recent")
    other.load_state_dict(buf.state_dict())
    buf.extend(episodes([5], [6]))
    other.extend(episodes([5], [6]))
    ranks = [sorted(b.entries(6)["rank"].tolist()) for b in (other, buf)]
    assert ranks[0] == ranks[1] == [1.0, 2.0, 5.0]
    with pytest.raises(ValueError, match="mode must be one of"):
        EliteEpisodeBuffer(3, mode="newest")


def test_weighted_nll_is_eq10_weighted_per_agent():
    from smaddpg_trl.modules import PointerSeq2Seq

    torch.manual_seed(0)
    net = PointerSeq2Seq(5, 4, hidden=16)
    obs, lm = torch.randn(2, 3, 5), torch.randn(2, 3, 4)
    mask, lm_mask = torch.ones(2, 3, dtype=torch.bool), torch.ones(2, 3, dtype=torch.bool)
    a = torch.tensor([[0, 1, 2], [2, 0, 1]])
    lp = net.log_prob(obs, mask, lm, lm_mask, a)
    w = torch.tensor([[1.0, 0.0, 2.0], [0.0, 0.5, 0.0]])
    want = -(lp * w).sum() / w.sum()
    torch.testing.assert_close(net.nll(obs, mask, lm, lm_mask, a, weight=w), want)
    torch.testing.assert_close(net.nll(obs, mask, lm, lm_mask, a), -lp.mean())
