"""The scale schedule: ``(scale, episodes)`` phases, cycled or holding the last, applied per episode (env j of a
round runs episode E + j). The paper's N = 6·⌊(E mod 600)/300⌋ + 6 is ``[(6, 300), (12, 300)]`` cycled."""

from __future__ import annotations

import torch


class Schedule:
    def __init__(self, phases: list, cycle: bool = True, default: int = 6):
        phases = [(int(s), int(e)) for s, e in phases] or [(int(default), 1)]
        self.phases, self.cycle = phases, cycle
        self.scales = torch.tensor([s for s, _ in phases])
        self.bounds = torch.cumsum(torch.tensor([e for _, e in phases]), 0)  # end of each phase
        self.period = int(self.bounds[-1])

    def n_agents(self, episodes: torch.Tensor) -> torch.Tensor:
        """Scale of each (0-based) episode index [B] -> [B] int64."""
        e = episodes.cpu().long()
        e = e % self.period if self.cycle else e.clamp(max=self.period - 1)
        return self.scales[torch.searchsorted(self.bounds, e, right=True)].to(episodes.device)

    def switches(self, first: int, last: int) -> list[tuple[int, int, int]]:
        """Phases as (start episode, end episode, scale) covering [first, last) — for shading curves."""
        scales, counts = torch.unique_consecutive(self.n_agents(torch.arange(first, last)), return_counts=True)
        ends = (first + counts.cumsum(0)).tolist()
        return [(e - c, e, n) for n, c, e in zip(scales.tolist(), counts.tolist(), ends)]
