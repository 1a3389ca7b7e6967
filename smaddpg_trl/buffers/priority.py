"""A replay sampler that draws each stored transition in proportion to a priority stored with it (the flight
extension's near-miss replay, `FlightConfig.near_miss_priority`).

TorchRL's `PrioritizedSampler` needs its C++ sum tree, which the torchrl 0.14 wheel's extension does not provide
against torch 2.13. These priorities are fixed when a transition is stored (no TD-error updates), so no tree is
needed: one `torch.multinomial` over the stored priority column draws a minibatch exactly (alpha 1, no importance
weights), and a buffer refilled from a checkpoint samples as before.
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
