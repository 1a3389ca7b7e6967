"""The central parameters θ_N of SMADDPG's local network and their two-way soft sync (eqs. 8–9).

After each local update Alg. 1 (lines 22–25) visits the agents i = 0 … N−1 in order:

    θ_N ← τ θ_i + (1 − τ) θ_N          (eq. 8: the centre absorbs agent i)
    θ_i ← τ θ_N + (1 − τ) θ_i          (eq. 9: agent i is pulled toward the updated centre)

Agent i thus sees a centre that has absorbed agents 0 … i. With c_i the number of active agents up to i,

    θ_N^(i) = (1−τ)^{c_i} θ_N + τ Σ_{j<=i active} (1−τ)^{c_i − c_j} θ_j,

one lower-triangular matrix product over the agent dim, so `CentralSync` computes the sequential result with no
loop over agents. Inactive slots take no part. TorchRL's `SoftUpdate` does not fit: it lerps one target towards one
source, where here one centre exchanges with N stacked agents in a prescribed order."""

from __future__ import annotations

import torch
from tensordict import TensorDictBase


class CentralSync:
    """Two-way soft sync of ``local`` parameters [n_slots, ...] and one central copy (default: their mean)."""

    def __init__(self, local: TensorDictBase, tau: float, central: TensorDictBase | None = None):
        if not 0.0 < tau <= 1.0:
            raise ValueError(f"tau must be in (0, 1], got {tau!r}")
        self.local, self.tau = local, float(tau)
        self.n_slots = local.batch_size[0] if local.batch_dims else 0
        if not self.n_slots:
            raise ValueError("local parameters need a leading agent dim (batch_size [n_agents])")
        self.central = (local.detach().mean(0) if central is None else central.detach()).clone()

    @torch.no_grad()
    def __call__(self, active: torch.Tensor | None = None) -> None:
        """Apply eqs. 8–9 over the active agents, in index order, in place."""
        dev = next(iter(self.central.values(True, True))).device
        a = torch.ones(self.n_slots, device=dev) if active is None else active.to(dev).float()
        c = torch.cumsum(a, 0)  # active agents visited up to and including i
        # no "any agent active?" check (a host sync): with none active W = 0 and keep = 1, nothing changes.
        # W_ij = τ (1−τ)^{c_i − c_j} a_j for j <= i, stable for every τ in (0, 1] (0^0 = 1 at τ = 1)
        keep = (1.0 - self.tau) ** c
        expo = (c.view(-1, 1) - c.view(1, -1)).clamp_min(0.0)
        W = torch.tril(self.tau * (1.0 - self.tau) ** expo) * a.view(1, -1)
        # every parameter tensor at once, flattened side by side [n, P] (the columns do not mix)
        local = [self.local.get(k).data.view(self.n_slots, -1) for k in self.central.keys(True, True)]  # views of θ_i
        centre = [v.view(1, -1) for v in self.central.values(True, True)]
        flat, th_n = torch.cat(local, 1), torch.cat(centre, 1)
        seq = keep.view(-1, 1) * th_n + W @ flat  # the centre after agent i, row i
        new_i = flat + a.view(-1, 1) * self.tau * (seq - flat)  # eq. 9 with that centre
        sizes = [t.shape[1] for t in local]
        torch._foreach_copy_(local, list(new_i.split(sizes, 1)))
        torch._foreach_copy_(centre, list(seq[-1:].split(sizes, 1)))  # after the last slot = the last active agent

    @torch.no_grad()
    def spawn(self, slots: torch.Tensor) -> None:
        """Start the agents in ``slots`` (bool [n_slots] or indices) from the central parameters (a scale-up)."""
        idx = slots.nonzero().squeeze(-1) if slots.dtype == torch.bool else slots
        for key, th_n in self.central.items(True, True):
            self.local.get(key).data[idx] = th_n
