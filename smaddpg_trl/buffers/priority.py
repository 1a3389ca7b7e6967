"""A replay sampler that draws each transition in proportion to a priority stored with it (the flight extension's
near-miss replay). TorchRL's `PrioritizedSampler` needs a C++ sum tree the torchrl 0.14 wheel lacks against torch
2.13; fixed priorities need none: one `torch.multinomial` over the stored column, and a refilled buffer keeps them.
"""

from __future__ import annotations

import torch
from torchrl.data.replay_buffers.samplers import RandomSampler


class StoredPrioritySampler(RandomSampler):
    """P(i) = p_i / Σ_j p_j over the filled part of the storage, p the stored ``key`` (a float per item, > 0)."""

    def __init__(self, key: str):
        super().__init__()
        self.key = key

    def sample(self, storage, batch_size: int) -> tuple[torch.Tensor, dict]:
        n = len(storage)
        if n == 0:
            raise RuntimeError("cannot sample from an empty replay buffer")
        p = storage[:n].get(self.key)  # views of the storage's tensors, not a copy
        return torch.multinomial(p.reshape(n), batch_size, replacement=True), {}
