"""The replay buffers' storage: `LazyTensorStorage` whose minibatch read (a sampler's 1-D index) is one
``index_select`` per tensor, not TensorDict's advanced indexing (several times the copy); other reads as the parent's.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase, is_tensor_collection
from torchrl.data import LazyTensorStorage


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
