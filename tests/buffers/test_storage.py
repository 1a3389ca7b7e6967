"""`GatherStorage`: the replay buffers' minibatch read by one index_select per stored tensor gives what TorchRL's
`LazyTensorStorage` gives (values, dtypes, nested batch sizes), for every read a buffer makes."""

from __future__ import annotations

import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from smaddpg_trl.buffers.storage import GatherStorage


def transitions(n: int, start: int) -> TensorDict:
    g = torch.Generator().manual_seed(start)
    agents = TensorDict({"observation": torch.randn(n, 6, 83, generator=g).transpose(0, 1).contiguous().transpose(0, 1),
                         "mask": torch.rand(n, 6, generator=g) > 0.3}, batch_size=[n, 6])
    nxt = TensorDict({"agents": agents.clone(), "reward": torch.randn(n, 1, generator=g)}, batch_size=[n])
    return TensorDict({"agents": agents, "next": nxt, "step": torch.arange(start, start + n)}, batch_size=[n])


def test_a_sampled_minibatch_equals_the_parents_and_so_do_slices():
    bufs = [TensorDictReplayBuffer(storage=s(50), batch_size=32) for s in (LazyTensorStorage, GatherStorage)]
    for i in range(4):  # past capacity: the writer wraps around
        for b in bufs:
            b.extend(transitions(16, 16 * i))
    for _ in range(3):
        rng = torch.get_rng_state()
        want = bufs[0].sample()
        torch.set_rng_state(rng)
        got = bufs[1].sample()
        assert set(got.keys(True, True)) == set(want.keys(True, True))
        for k in want.keys(True, True):
            assert got.get(k).dtype == want.get(k).dtype and torch.equal(got.get(k), want.get(k)), k
        assert got["agents"].batch_size == want["agents"].batch_size == torch.Size([32, 6])
        assert got["next", "agents"].batch_size == torch.Size([32, 6]) and got["next"].batch_size == torch.Size([32])
    assert (bufs[1].storage[:20] == bufs[0].storage[:20]).all()  # a slice (the checkpoint's read) is the parent's
    idx = torch.tensor([3, 3, 49, 0])
    assert (bufs[1].storage.get(idx) == bufs[0].storage.get(idx)).all()  # repeated indices, the last row
