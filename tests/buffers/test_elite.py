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
    assert sorted(buf.values(6).tolist()) == [4.0, 5.0, 7.0]
    assert sorted(buf.values(12).tolist()) == [3.0, 8.0, 9.0]  # 0 < 3 never enters a full top-3
    s = buf.sample(16, n_agents=6)
    assert set(s["rank"].tolist()) <= {4.0, 5.0, 7.0} and (s["n_agents"] == 6).all()


def test_state_dict_round_trip():
    buf = EliteEpisodeBuffer(capacity=2)
    buf.extend(episodes([1, 5, 2], [6, 6, 12]))
    other = EliteEpisodeBuffer(capacity=1)
    other.load_state_dict(buf.state_dict())
    assert sorted(other.values(6).tolist()) == [1.0, 5.0] and other.values(12).tolist() == [2.0]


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
