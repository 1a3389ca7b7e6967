"""The elite-episode memory M of SMADDPG's global network (Alg. 1 lines 15, 27–28).

Each entry is one episode's (global observation sequence, personality action sequence, value),
padded to ``max_agents`` with a mask. The memory keeps the top-K entries *per scale* (an episode
at N = 6 never competes with one at N = 12), each scale in a TorchRL `TensorDictReplayBuffer`
whose `TensorDictMaxValueWriter` keeps the best entries by ``rank_key``.

What the rank compares is the caller's choice (SPEC §3): `rank_values` gives the paper's raw
episode return (``mode="raw"``), or the return relative to the mean of the K rollouts that share a
start state (``mode="relative"``, as POMO does for routing), which compares like with like.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import LazyTensorStorage, RoundRobinWriter, TensorDictMaxValueWriter, TensorDictReplayBuffer
from torchrl.data.replay_buffers.samplers import RandomSampler


def rank_values(returns: torch.Tensor, mode: str = "raw", group: torch.Tensor | None = None) -> torch.Tensor:
    """Values to rank episodes by.

    returns: [E] episode returns. mode ``"raw"``: the returns themselves (Alg. 1). ``"relative"``:
    the return minus the mean return of the episodes with the same ``group`` id [E] (same start
    state); a group of one gets 0.
    """
    if mode == "raw":
        return returns
    if mode != "relative":
        raise ValueError(f"mode must be 'raw' or 'relative', got {mode!r}")
    if group is None:
        raise ValueError("mode='relative' needs the start-state group id of every episode")
    ids, inv = torch.unique(group, return_inverse=True)
    shape = (len(ids), *returns.shape[1:])  # trailing dims (per-slot returns [E, n]) are kept apart
    sums = torch.zeros(shape, dtype=returns.dtype, device=returns.device).index_add_(0, inv, returns)
    counts = torch.zeros(shape, dtype=returns.dtype, device=returns.device).index_add_(
        0, inv, torch.ones_like(returns))
    return returns - (sums / counts)[inv]


def slot_advantages(values: torch.Tensor, mask: torch.Tensor, group: torch.Tensor,
                    causal: bool = False) -> torch.Tensor:
    """Per-agent credit (the paper's R^seq = (r_0 … r_{N−1}), compared like with like), both signs [E, n].

    values: [E, n] each slot's return; mask: [E, n] bool (active slots); group: [E] start-state ids.
    Slot i's advantage A_i is its return minus the mean return of slot i over the episodes of its start
    state. With ``causal`` (one-to-one targets, where pick i also decides what is left for the slots after
    it) pick i is credited with A_i + A_{i+1} + … + A_{n−1}, the outcomes it can influence (reward-to-go
    along the decoding order); otherwise with A_i alone. In units of the mean |credit| over the active slots
    of all the episodes given (scale-free across rewards).
    """
    adv = rank_values(values.float(), "relative", group) * mask
    if causal:
        adv = (adv.flip(-1).cumsum(-1).flip(-1)) * mask
    scale = adv.abs().sum() / mask.sum().clamp_min(1)
    return adv / scale.clamp_min(1e-8)


def slot_weights(values: torch.Tensor, mask: torch.Tensor, group: torch.Tensor, causal: bool = False) -> torch.Tensor:
    """The elite memory's per-pick weights in eq. 10: the positive part of `slot_advantages` (a pick no better
    than its group's mean gets 0)."""
    return slot_advantages(values, mask, group, causal).clamp_min(0.0)


class EliteEpisodeBuffer:
    """``capacity`` episodes per scale: the top ones by ``rank_key`` (``mode="best"``, Alg. 1's all-time
    elite) or the most recent ones offered (``mode="recent"``: the memory refreshes, so labels the policy
    has since improved on age out instead of being imitated forever).

    Entries are TensorDicts of batch ``[E]`` with at least ``"n_agents"`` (int64 [E]) and
    ``rank_key`` ([E] float); everything else (e.g. ``"observation"`` [E, M, d], ``"mask"``
    [E, M], ``"target"`` [E, M], per-slot ``"weight"`` [E, M]) is stored as given.
    """

    MODES = ("best", "recent")

    def __init__(self, capacity: int, rank_key: str = "rank", device: str | torch.device = "cpu",
                 mode: str = "best"):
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
        """Offer episodes; per scale, only those that beat the current K-th best are kept."""
        n = episodes.get("n_agents")
        for scale in torch.unique(n).tolist():  # a handful of scales, not a loop over episodes
            self._buffer(int(scale)).extend(episodes[n == scale].to(self.device))

    def entries(self, n_agents: int) -> TensorDictBase | None:
        """Every entry kept at a scale, in storage order (None if there are none)."""
        b = self._buffers.get(n_agents)
        return None if b is None or len(b) == 0 else b.storage[: len(b)]

    def values(self, n_agents: int) -> torch.Tensor:
        """The rank values currently kept at a scale (unsorted)."""
        b = self._buffers.get(n_agents)
        return torch.empty(0) if b is None or len(b) == 0 else b[:][self.rank_key]

    def sample(self, batch_size: int, n_agents: int | None = None) -> TensorDictBase:
        """A random minibatch of elite episodes of one scale (default: the scale with most entries)."""
        if not self._buffers:
            raise ValueError("the elite buffer is empty")
        if n_agents is None:
            n_agents = max(self._buffers, key=lambda k: len(self._buffers[k]))
        if n_agents not in self._buffers:
            raise ValueError(f"no elite episodes at n_agents={n_agents}; stored scales: {self.scales}")
        return self._buffers[n_agents].sample(batch_size)

    def state_dict(self) -> dict:
        return {"capacity": self.capacity, "rank_key": self.rank_key, "mode": self.mode,
                "scales": {n: self.entries(n).cpu() for n, b in self._buffers.items() if len(b)},
                # the FIFO cursor (TensorDictMaxValueWriter has no state_dict: "best" rebuilds its heap on extend)
                "writers": {n: b.writer.state_dict() for n, b in self._buffers.items()
                            if len(b) and self.mode == "recent"}}

    def load_state_dict(self, state: dict) -> None:
        self.capacity, self.rank_key = state["capacity"], state["rank_key"]
        self.mode = state.get("mode", "best")
        self._buffers = {}
        for n, data in state["scales"].items():
            b = self._buffer(int(n))
            b.extend(TensorDict(data).to(self.device) if isinstance(data, dict) else data)
            if self.mode == "recent" and n in state.get("writers", {}):  # the FIFO cursor: which entry ages next
                b.writer.load_state_dict(state["writers"][n])
