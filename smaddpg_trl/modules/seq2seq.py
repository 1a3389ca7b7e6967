"""SMADDPG's global network (paper §4.2, eq. 10): a Seq2Seq pointer network from the N active agents'
observations (and the landmarks) to one landmark per agent.

* encoder: an MLP embedding per agent, self-attention over the agents (padded slots masked); landmark keys: an MLP
  embedding per landmark, cross-attending to the encoded agents;
* pointer decoder: agents choose in index order, agent i's query its code plus the mean embedding of the landmarks
  already chosen, scored ``C · tanh(q·k/√H)`` (Bello et al.). With ``unique`` a taken landmark is masked while an
  untaken one remains. `log_prob` scores all positions at once from prefix sums; sampling runs the N-step loop."""

from __future__ import annotations

import math

import torch
from torch import nn

from .sets import relu_mlp

NEG = -1e9


class PointerSeq2Seq(nn.Module):
    def __init__(self, obs_dim: int, landmark_dim: int, hidden: int = 64, heads: int = 4, layers: int = 2,
                 clip: float = 10.0, unique: bool = True):
        super().__init__()
        self.hidden, self.clip, self.unique = hidden, clip, unique
        self.agent_embed = relu_mlp(obs_dim, hidden, hidden, 1)
        layer = nn.TransformerEncoderLayer(hidden, heads, 2 * hidden, dropout=0.0, batch_first=True)
        self.encoder = nn.TransformerEncoder(layer, layers, enable_nested_tensor=False)
        self.landmark_embed = relu_mlp(landmark_dim, hidden, hidden, 1)
        self.cross = nn.MultiheadAttention(hidden, heads, batch_first=True)
        self.q, self.k = nn.Linear(hidden, hidden), nn.Linear(hidden, hidden)
        self.ctx = nn.Linear(hidden, hidden, bias=False)

    def encode(self, obs, mask, lm, lm_mask):
        """obs [B,N,d], mask [B,N] bool, lm [B,L,dl], lm_mask [B,L] bool -> codes [B,N,H], keys, lm codes."""
        h = self.encoder(self.agent_embed(obs), src_key_padding_mask=~mask)
        e = self.landmark_embed(lm)
        # agent-free envs do not exist (n_agents >= 1), so every attention row has a valid key
        e = e + self.cross(e, h, h, key_padding_mask=~mask, need_weights=False)[0]
        return h, self.k(e), e

    def _logits(self, h, keys, ctx, allowed):
        s = self.clip * torch.tanh((self.q(h + self.ctx(ctx)) @ keys.transpose(-1, -2)) / math.sqrt(self.hidden))
        return s.masked_fill(~allowed, NEG)

    def allowed_given(self, prev: torch.Tensor, lm_mask: torch.Tensor) -> torch.Tensor:
        """Landmarks agent i may pick, ``prev`` [B, N, L] marking those taken by active agents before i."""
        if not self.unique:
            return lm_mask.unsqueeze(1).expand_as(prev)
        taken = prev > 0
        free_left = (lm_mask.unsqueeze(1) & ~taken).any(-1, keepdim=True)
        return lm_mask.unsqueeze(1) & (~taken | ~free_left)

    def log_prob(self, obs, mask, lm, lm_mask, actions):
        """Log-probability of each agent's given landmark [B, N] (0 for inactive agents)."""
        h, keys, e = self.encode(obs, mask, lm, lm_mask)
        onehot = torch.nn.functional.one_hot(actions, lm.shape[1]).float() * mask.unsqueeze(-1)
        prev = torch.cumsum(onehot, 1) - onehot  # chosen strictly before i
        ctx = (prev @ e) / prev.sum(-1, keepdim=True).clamp_min(1.0)
        logp = torch.log_softmax(self._logits(h, keys, ctx, self.allowed_given(prev, lm_mask)), -1)
        return logp.gather(-1, actions.unsqueeze(-1)).squeeze(-1) * mask

    def nll(self, obs, mask, lm, lm_mask, actions, weight: torch.Tensor | None = None) -> torch.Tensor:
        """Eq. 10 as a loss: −(1/N) Σ_n log p(a_n | a_<n, o), averaged over active agents; with ``weight``
        [B, N] (per-agent credit, SMADDPG's elite memory) the weighted mean −Σ w_n log p / Σ w_n."""
        lp = self.log_prob(obs, mask, lm, lm_mask, actions)
        w = mask.to(lp.dtype) if weight is None else weight * mask
        return -((lp * w).sum() / w.sum().clamp_min(1e-8))

    @torch.no_grad()
    def act(self, obs, mask, lm, lm_mask, greedy: bool = False, generator: torch.Generator | None = None,
            epsilon: float = 0.0):
        """A landmark for every agent: (actions [B, N] int64, log-probs [B, N]). Sampling draws from
        (1 − ε)·p + ε·uniform over the allowed landmarks: once p fits the elite memory it is nearly deterministic."""
        (B, N), L = mask.shape, lm.shape[1]
        h, keys, e = self.encode(obs, mask, lm, lm_mask)
        prev = torch.zeros(B, L, device=obs.device)
        acts = torch.zeros(B, N, dtype=torch.long, device=obs.device)
        lps = torch.zeros(B, N, device=obs.device)
        for i in range(N):  # autoregressive over the agent sequence; N is small, once per assignment
            ctx = (prev.unsqueeze(1) @ e) / prev.sum(-1).clamp_min(1.0).view(B, 1, 1)
            allowed = self.allowed_given(prev.unsqueeze(1), lm_mask)
            logits = self._logits(h[:, i : i + 1], keys, ctx, allowed).squeeze(1)
            logp = torch.log_softmax(logits, -1)
            if not greedy and epsilon > 0:
                ok = allowed.squeeze(1).float()
                logp = torch.log((1 - epsilon) * logp.exp() + epsilon * ok / ok.sum(-1, keepdim=True))
            a = logits.argmax(-1) if greedy else torch.multinomial(logp.exp(), 1, generator=generator).squeeze(-1)
            acts[:, i] = a
            lps[:, i] = logp.gather(-1, a.unsqueeze(-1)).squeeze(-1) * mask[:, i]
            prev = prev + torch.nn.functional.one_hot(a, L).float() * mask[:, i : i + 1]
        return acts, lps

    @torch.no_grad()
    def act_orders(self, obs, mask, lm, lm_mask):
        """The greedy decode in every rotation of the agent order (one batch of B·N), the one this network scores
        highest (summed log-probability) kept and mapped back to the agents' order: the encoder is permutation-
        equivariant, so each rotation is the same network deciding in another order (POMO's multiple greedy rollouts,
        Kwon et al. 2020, chosen by the network's own score, not the task's cost)."""
        (B, N), r = mask.shape, torch.arange(mask.shape[1], device=mask.device)
        o = (r + r.view(-1, 1)) % N  # [N orders, N slots]
        a, lp = self.act(obs[:, o].flatten(0, 1), mask[:, o].flatten(0, 1), lm.repeat_interleave(N, 0),
                         lm_mask.repeat_interleave(N, 0), greedy=True)
        best = lp.sum(-1).view(B, N).argmax(-1)
        back, rows = o[best].argsort(-1), torch.arange(B, device=mask.device)
        return a.view(B, N, N)[rows, best].gather(1, back), lp.view(B, N, N)[rows, best].gather(1, back)
