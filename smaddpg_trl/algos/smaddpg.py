"""SMADDPG (paper §4, Alg. 1): a goal-conditioned local DDPG network with a central parameter
network, and a Seq2Seq global network that assigns the targets.

* Local network (the ``"agents"`` group): one actor/critic per slot, trained every step on the
  *flight* reward — eq. 20 with respect to the UAV's assigned target (SPEC §3, division of labour)
  — and soft-synced both ways with the central parameters after every update (eqs. 8–9,
  `CentralSync`). Slots that become active when the scale grows start from the central parameters.
  Other groups of the same side (the speaker) are plain DDPG learners on their task reward.
* Global network (`PointerSeq2Seq`): at ``scenario.assign_step`` it maps the agents' observation
  sequence (and the landmarks) to one target per agent — sampled while training, greedy in
  evaluation — held for the episode. After every round the episodes enter the elite memory
  (top-K per scale by the agents' task return, `EliteEpisodeBuffer`), and the network takes
  ``global_updates`` maximum-likelihood steps (eq. 10) on elite minibatches. The local network
  trains during the rollout, the global one after it: never at the same time.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase

from ..buffers import EliteEpisodeBuffer
from ..buffers.elite import rank_values
from ..config import AlgoConfig
from ..modules import CentralSync
from ..modules.seq2seq import PointerSeq2Seq
from .base import Algorithm, RoundInfo, register


@dataclass
class SMADDPGConfig(AlgoConfig):
    name: str = "smaddpg"
    central_tau: float | None = None
    """τ of eqs. 8–9 (null: ``tau``)."""
    global_lr: float = 1e-3
    global_hidden: int = 64
    elite_capacity: int = 512
    """K: elite episodes kept per scale."""
    global_updates: int = 8
    """Maximum-likelihood steps of the global network after each round."""
    global_batch: int = 256
    assign_epsilon: float = 0.2
    """Exploration of the assignment while training: each pick is uniform over the allowed targets with
    this probability (the pointer's own distribution collapses once it fits the elite memory)."""
    rank: str = "relative"
    """Elite ranking: ``raw`` episode return (Alg. 1), or ``relative``: the return minus the mean of the
    ``start_group`` rollouts that share its start state (the trainer makes those groups)."""
    start_group: int = 8
    """K rollouts per start state when ``rank=relative``."""


def landmark_features(td: TensorDictBase, center: torch.Tensor, half: torch.Tensor, v_max: float) -> torch.Tensor:
    """What the pointer decoder scores: each landmark's position (arena-normalised), velocity and the
    scenario's flags (goal, colour) [B, L, f]."""
    lm = td.get("landmarks")
    feats = [(lm.get("position") - center) / half, lm.get("velocity") / v_max]
    for k in sorted(lm.keys()):
        if k not in ("position", "velocity", "mask"):
            v = lm.get(k)
            feats.append(v.float().reshape(*v.shape[:2], -1))
    return torch.cat(feats, -1)


@register
class SMADDPG(Algorithm):
    name = "smaddpg"
    config_class = SMADDPGConfig

    def __init__(self, cfg: SMADDPGConfig, env, groups, device, total_steps):
        super().__init__(cfg, env, groups, device, total_steps)
        if not 0.0 <= cfg.assign_epsilon <= 1.0:
            raise ValueError(f"algo.assign_epsilon must be in [0, 1], got {cfg.assign_epsilon!r}")
        if cfg.rank not in ("raw", "relative"):
            raise ValueError(f"algo.rank must be 'raw' or 'relative', got {cfg.rank!r}")
        if cfg.rank == "relative" and cfg.start_group < 2:
            raise ValueError(f"algo.start_group must be >= 2 with rank=relative, got {cfg.start_group}")
        self.start_group = cfg.start_group if cfg.rank == "relative" else 1
        tau = cfg.central_tau if cfg.central_tau is not None else cfg.tau
        self.local = self.learners["agents"]
        self.syncs = [CentralSync(p, tau) for p in self.local.mlp_params]
        self.M = env.full_observation_spec["agents", "observation"].shape[-2]
        w = env.world
        self._lm_norm = (w.center.view(1, 1, 3), w.half.view(1, 1, 3), float(env.cfg.v_max))
        self.context = env.scenario.global_context
        obs, _, lm, _ = self._inputs(env.fake_tensordict())  # the global network's input sizes
        obs_dim, lm_dim = obs.shape[-1], lm.shape[-1]
        self.global_net = PointerSeq2Seq(obs_dim, lm_dim, hidden=cfg.global_hidden,
                                         unique=env.scenario.unique_targets).to(device)
        self.opt_global = torch.optim.Adam(self.global_net.parameters(), lr=cfg.global_lr)
        self.elite = EliteEpisodeBuffer(cfg.elite_capacity, rank_key="rank", device=device)
        self.active = torch.zeros(self.M, dtype=torch.bool, device=device)  # slots any env of this round uses
        self.seen = torch.zeros(self.M, dtype=torch.bool, device=device)  # slots that were ever active

    def reward_key(self, group: str) -> str:
        return "flight_reward" if group == "agents" else "reward"

    def loss_keys(self) -> list[str]:
        return super().loss_keys() + ["global/loss_nll"]

    def begin_round(self, td: TensorDictBase) -> None:
        self.active = td.get(("agents", "mask")).any(0)
        new = self.active & ~self.seen
        if bool(new.any()) and bool(self.seen.any()):  # once per round; scale-up: start from θ_N (actor and critic)
            for sync in self.syncs:
                sync.spawn(new)
        self.seen |= self.active

    def update(self, batch: TensorDictBase) -> dict[str, torch.Tensor]:
        out = super().update(batch)
        for sync in self.syncs:  # eqs. 8–9 after every local update (Alg. 1 lines 22–25)
            sync(self.active)
        return out

    def _inputs(self, td: TensorDictBase):
        obs = td.get(("agents", "observation"))
        if self.context:  # the same side's per-slot knowledge (the speaker's goal colours) joins each token
            ctx = td.get((self.context, "observation"))
            obs = torch.cat([obs, ctx.reshape(*obs.shape[:2], -1)], -1)
        return obs, td.get(("agents", "mask")), landmark_features(td, *self._lm_norm), td.get(("landmarks", "mask"))

    @torch.no_grad()
    def choose_targets(self, td: TensorDictBase, explore: bool) -> torch.Tensor:
        targets, _ = self.global_net.act(*self._inputs(td), greedy=not explore,
                                         epsilon=self.cfg.assign_epsilon if explore else 0.0)
        return targets

    def end_round(self, info: RoundInfo) -> dict[str, torch.Tensor]:
        if info.decision is None:
            return {}
        obs, mask, lm, lm_mask = self._inputs(info.decision)
        B = obs.shape[0]
        episodes = TensorDict({"observation": obs, "mask": mask, "landmarks": lm, "landmarks_mask": lm_mask,
                               "target": info.targets, "n_agents": info.n_agents, "rank": self._rank(info.returns)},
                              batch_size=[B])
        self.elite.extend(episodes)
        losses = []
        for scale in self.elite.scales:  # a handful of scales
            for _ in range(self.cfg.global_updates):
                b = self.elite.sample(self.cfg.global_batch, scale)
                loss = self.global_net.nll(b["observation"], b["mask"], b["landmarks"], b["landmarks_mask"],
                                           b["target"])
                self.opt_global.zero_grad(set_to_none=True)
                loss.backward()
                self.opt_global.step()
                losses.append(loss.detach())
        return {"global/loss_nll": torch.stack(losses).mean()} if losses else {}

    def _rank(self, returns: torch.Tensor) -> torch.Tensor:
        group = torch.arange(len(returns), device=returns.device) // self.start_group
        return rank_values(returns.float(), self.cfg.rank, group if self.cfg.rank == "relative" else None)

    def parameters(self) -> list[torch.Tensor]:
        central = [v for sync in self.syncs for v in sync.central.values(True, True)]
        return super().parameters() + list(self.global_net.parameters()) + central

    def state_dict(self) -> dict:
        s = super().state_dict()
        s.update(central=[sync.central.clone() for sync in self.syncs], global_net=self.global_net.state_dict(),
                 opt_global=self.opt_global.state_dict(), elite=self.elite.state_dict(), seen=self.seen.clone())
        return s

    def load_state_dict(self, state: dict) -> None:
        super().load_state_dict(state)
        for sync, c in zip(self.syncs, state["central"]):
            sync.central.update_(c)
        self.global_net.load_state_dict(state["global_net"])
        self.opt_global.load_state_dict(state["opt_global"])
        self.elite.load_state_dict(state["elite"])
        self.seen = state["seen"].to(self.device)
