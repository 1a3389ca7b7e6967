"""`GatherStorage`: a `LazyTensorStorage` whose minibatch read (a 1-D index) is one ``index_select`` per tensor, not
TensorDict's advanced indexing (several times the copy). `StoredPrioritySampler`: the near-miss replay; TorchRL's
`PrioritizedSampler` needs a C++ sum tree the torchrl 0.14 wheel lacks against torch 2.13, and fixed priorities need
none (one `torch.multinomial` over the stored column; a refilled buffer keeps them)."""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase, is_tensor_collection
from torchrl.data import LazyTensorStorage
from torchrl.data.replay_buffers.samplers import RandomSampler


def take(td: TensorDictBase, index: torch.Tensor) -> TensorDictBase:
    """``td[index]`` for a 1-D long ``index`` along the first dim: the same values and nested batch sizes."""
    out = {k: take(v, index) if is_tensor_collection(v) else v.index_select(0, index) for k, v in td.items()}
    return TensorDict(out, batch_size=[index.shape[0], *td.batch_size[1:]], device=td.device)


class GatherStorage(LazyTensorStorage):
    def get(self, index):
        if (torch.is_tensor(index) and index.dim() == 1 and index.dtype == torch.long and self.initialized
                and is_tensor_collection(self._storage)):
            return take(self._storage, index)  # sampled indices are < len(self): no slice to the filled part
        return super().get(index)


class StoredPrioritySampler(RandomSampler):
    """P(i) = p_i / Σ_j p_j over the filled part of the storage, p the stored ``key`` (a float per item, > 0)."""

    def __init__(self, key: str):
        super().__init__()
        self.key = key

    def sample(self, storage, batch_size: int) -> tuple[torch.Tensor, dict]:
        n = len(storage)  # > 0: the trainer samples once warm
        p = storage[:n].get(self.key)  # views of the storage's tensors, not a copy
        return torch.multinomial(p.reshape(n), batch_size, replacement=True), {}
