"""The elite-episode memory M of SMADDPG's global network (Alg. 1 lines 15, 27–28), and the credit it ranks by.
Each entry is one episode's (observations, personality actions, value), padded to ``max_agents`` with a mask; K
entries per scale (N = 6 never competes with N = 12), each scale a TorchRL `TensorDictReplayBuffer`."""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import LazyTensorStorage, RoundRobinWriter, TensorDictMaxValueWriter, TensorDictReplayBuffer
from torchrl.data.replay_buffers.samplers import RandomSampler


def rank_values(returns: torch.Tensor, mode: str = "raw", group: torch.Tensor | None = None) -> torch.Tensor:
    """Values to rank episodes [E] by: ``"raw"`` returns (Alg. 1), or ``"relative"``: minus the mean of the episodes
    of the same start state (``group`` [E], as POMO); trailing dims are kept apart."""
    if mode == "raw":
        return returns
    if mode != "relative":
        raise ValueError(f"mode must be 'raw' or 'relative', got {mode!r}")
    if group is None:
        raise ValueError("mode='relative' needs the start-state group id of every episode")
    ids, inv = torch.unique(group, return_inverse=True)
    shape = (len(ids), *returns.shape[1:])
    sums = returns.new_zeros(shape).index_add_(0, inv, returns)
    counts = returns.new_zeros(shape).index_add_(0, inv, torch.ones_like(returns))
    return returns - (sums / counts)[inv]


def slot_weights(values: torch.Tensor, mask: torch.Tensor, group: torch.Tensor, causal: bool = False) -> torch.Tensor:
    """The elite memory's per-pick weights in eq. 10 [E, n], the paper's per-agent credit R^seq: slot i's return
    ``values`` minus slot i's mean over the episodes of its start state (``group`` [E]), its positive part. With
    ``causal`` (one-to-one targets: pick i decides what is left for the later slots) pick i gets A_i + … + A_{n−1},
    the reward-to-go along the decoding order. In units of the mean |credit| over the active slots (``mask``)."""
    adv = rank_values(values.float(), "relative", group) * mask
    if causal:
        adv = (adv.flip(-1).cumsum(-1).flip(-1)) * mask
    scale = adv.abs().sum() / mask.sum().clamp_min(1)
    return (adv / scale.clamp_min(1e-8)).clamp_min(0.0)


class EliteEpisodeBuffer:
    """``capacity`` episodes per scale: the top ones by ``rank_key`` (``mode="best"``, Alg. 1), the latest offered
    (``"recent"``: labels the policy has since improved on age out) or the last ``extend``'s alone (``"round"``: no
    memory). Entries: TensorDicts [E] with at least ``"n_agents"`` and ``rank_key``, stored as given."""

    MODES = ("best", "recent", "round")

    def __init__(self, capacity: int, rank_key: str = "rank", device: str | torch.device = "cpu", mode: str = "best"):
        if not (isinstance(capacity, int) and capacity >= 1):
            raise ValueError(f"capacity must be an integer >= 1, got {capacity!r}")
        if mode not in self.MODES:
            raise ValueError(f"mode must be one of {self.MODES}, got {mode!r}")
        self.capacity, self.rank_key, self.device, self.mode = capacity, rank_key, torch.device(device), mode
        self._buffers: dict[int, TensorDictReplayBuffer] = {}

    def _buffer(self, n: int) -> TensorDictReplayBuffer:
        if n not in self._buffers:
            writer = TensorDictMaxValueWriter(rank_key=self.rank_key) if self.mode == "best" else RoundRobinWriter()
            self._buffers[n] = TensorDictReplayBuffer(
                storage=LazyTensorStorage(self.capacity, device=self.device), writer=writer, sampler=RandomSampler())
        return self._buffers[n]

    @property
    def scales(self) -> list[int]:
        return sorted(self._buffers)

    def __len__(self) -> int:
        return sum(len(b) for b in self._buffers.values())

    def extend(self, episodes: TensorDictBase) -> None:
        """Offer episodes, split by scale."""
        n = episodes.get("n_agents")
        if self.mode == "round":
            self._buffers.clear()
        for scale in torch.unique(n).tolist():
            self._buffer(int(scale)).extend(episodes[n == scale].to(self.device))

    def entries(self, n_agents: int) -> TensorDictBase | None:
        """Every entry kept at a scale, in storage order (None if there are none)."""
        b = self._buffers.get(n_agents)
        return None if b is None or len(b) == 0 else b.storage[: len(b)]

    def sample(self, batch_size: int, n_agents: int) -> TensorDictBase:
        """A random minibatch of elite episodes of one scale."""
        if n_agents not in self._buffers:
            raise ValueError(f"no elite episodes at n_agents={n_agents}; stored scales: {self.scales}")
        return self._buffers[n_agents].sample(batch_size)

    def state_dict(self) -> dict:
        return {"capacity": self.capacity, "rank_key": self.rank_key, "mode": self.mode,
                "scales": {n: self.entries(n).cpu() for n, b in self._buffers.items() if len(b)},
                # the FIFO cursor ("best"'s writer has no state: it rebuilds its heap on extend)
                "writers": {n: b.writer.state_dict() for n, b in self._buffers.items()
                            if len(b) and self.mode != "best"}}

    def load_state_dict(self, state: dict) -> None:
        self.capacity, self.rank_key, self.mode = state["capacity"], state["rank_key"], state.get("mode", "best")
        self._buffers = {}
        for n, data in state["scales"].items():
            b = self._buffer(int(n))
            b.extend(TensorDict(data).to(self.device) if isinstance(data, dict) else data)
            if self.mode != "best" and n in state.get("writers", {}):
                b.writer.load_state_dict(state["writers"][n])
