"""SMADDPG (paper §4, Alg. 1) for either side: goal-conditioned local DDPG networks with central parameters, and a
Seq2Seq global network that assigns the targets.

* Local network (the side's UAV group with a personality action): one actor/critic per slot on the flight reward
  (eq. 20), soft-synced both ways with the central parameters after every update (eqs. 8-9, `CentralSync`), which
  new slots start from. The side's other groups are plain DDPG.
* Global network (`PointerSeq2Seq`): one target per UAV for the episode, at the assign step. Each round's episodes
  enter the elite memory M with per-slot credit; then ``global_updates`` weighted ML steps (eq. 10) on M."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase

from ..buffers.elite import EliteEpisodeBuffer, rank_values, slot_weights
from ..cli import Choice
from ..modules import CentralSync, PointerSeq2Seq
from .base import AlgoConfig, Algorithm, RoundInfo, load_actor, pad_slots, register

Rank = Choice("Rank", "raw relative")
Credit = Choice("Credit", "slot episode")
Memory = Choice("Memory", " ".join(EliteEpisodeBuffer.MODES))  # the elite memory's own modes


@dataclass
class SMADDPGConfig(AlgoConfig):
    name: str = "smaddpg"
    central_tau: float | None = None
    """τ of eqs. 8–9, in [0, 1] (null: ``tau``); 0 turns the central sync off (ablation)."""
    global_context: bool = True
    """The global network also reads the scenario's context group (the speaker's goals, as the paper's O^seq allows)."""
    global_lr: float = 5e-4
    global_hidden: int = 64
    elite_capacity: int = 512
    """K: elite episodes kept per scale."""
    global_updates: int = 2
    """Maximum-likelihood steps of the global network after each round."""
    global_batch: int = 256
    assign_epsilon: float = 0.2
    """Chance of a uniform training pick over the allowed targets (the pointer collapses once it fits M)."""
    rank: Rank = Rank.relative
    """Elite ranking: ``raw`` return (Alg. 1), or ``relative``: minus the mean of its start state's rollouts."""
    start_group: int = 8
    """K rollouts per start state when ``rank=relative``."""
    credit: Credit = Credit.slot
    """``slot`` (with ``rank=relative``): each slot's return against the same slot's in its start group (the paper's
    R^seq) weights that slot's pick in eq. 10; ``episode``: one number per episode, every pick imitated alike."""
    memory: Memory = Memory.recent
    """``recent``: the latest ``elite_capacity`` credited episodes per scale; ``best``: the all-time top by rank
    (Alg. 1); ``round`` (ablation): no memory, the latest round's credited episodes alone."""
    assign_step: int | None = None
    """Step at which this side's global network assigns (null: `Group.assign_step`, else ``scenario.assign_step``)."""

    @staticmethod
    def checks(a) -> list[tuple[bool, str, str, object]]:
        return AlgoConfig.checks(a) + [(a.policy_ema is None, "policy_ema", "null for smaddpg (its local actors "
                                        "follow the central parameters θ_N)", a.policy_ema)]


def landmark_features(td: TensorDictBase, center: torch.Tensor, half: torch.Tensor, v_max: float,
                      hidden: tuple[str, ...] = ()) -> torch.Tensor:
    """What the pointer decoder scores: each landmark's position (arena-normalised), velocity and the flags the
    deciding group may see (not ``hidden``) [B, L, f]."""
    lm = td.get("landmarks")
    feats = [(lm.get("position") - center) / half, lm.get("velocity") / v_max]
    for k in sorted(set(lm.keys()) - {"position", "velocity", "mask", *hidden}):
        v = lm.get(k)
        feats.append(v.float().reshape(*v.shape[:2], -1))
    return torch.cat(feats, -1)


def other_uav_features(td: TensorDictBase, groups: list[str], scale: float, v_max: float) -> torch.Tensor:
    """Per landmark, what the other side's UAVs show about it [B, L, 3]: the closest one's distance / scale, how many
    are within 20 m, the fastest closing speed / v_max (a pooling: the size does not depend on their number)."""
    lm = td.get(("landmarks", "position"))  # [B, L, 3]
    pos = torch.cat([td.get((g, "position")) for g in groups], 1)  # [B, U, 3]
    vel = torch.cat([td.get((g, "velocity")) for g in groups], 1)
    act = torch.cat([td.get((g, "mask")) for g in groups], 1).unsqueeze(1)  # [B, 1, U]
    rel = lm.unsqueeze(2) - pos.unsqueeze(1)  # [B, L, U, 3]
    d = rel.norm(dim=-1)
    closing = (vel.unsqueeze(1) * rel).sum(-1) / d.clamp_min(1e-6)
    d_min = d.masked_fill(~act, 10 * scale).amin(-1).clamp(max=10 * scale) / scale
    near = ((d <= 20.0) & act).float().sum(-1)
    fastest = closing.masked_fill(~act, -v_max).amax(-1) / v_max
    return torch.stack([d_min, near, fastest], -1)


@register
class SMADDPG(Algorithm):
    config_class = SMADDPGConfig
    needs_personality = True

    def __init__(self, cfg: SMADDPGConfig, env, groups, device, total_steps, imitation=None):
        specs = {g.name: g for g in env.groups}
        self.target_group = tg = next(g for g in groups if specs[g].personality)
        super().__init__(cfg, env, groups, device, total_steps, imitation)
        if not 0.0 <= cfg.assign_epsilon <= 1.0:
            raise ValueError(f"algo.assign_epsilon must be in [0, 1], got {cfg.assign_epsilon!r}")
        for key, choice in (("rank", Rank), ("credit", Credit), ("memory", Memory)):
            choice.check(f"algo.{key}", getattr(cfg, key))  # a config built in Python, not composed by Hydra
        if cfg.rank == "relative" and cfg.start_group < 2:
            raise ValueError(f"algo.start_group must be >= 2 with rank=relative, got {cfg.start_group}")
        self.start_group = cfg.start_group if cfg.rank == "relative" else 1
        self.slot_credit = cfg.credit == "slot" and cfg.rank == "relative"
        tau = cfg.central_tau if cfg.central_tau is not None else cfg.tau
        self.local = self.learners[tg]
        if not 0.0 <= tau <= 1.0:
            raise ValueError(f"algo.central_tau must be in [0, 1] (0: no central sync, the ablation), got {tau!r}")
        # nothing to sync: one network shared by the slots (a set group's, or share_params=true), or tau = 0
        unsynced = specs[tg].sets or cfg.share_params or tau == 0.0
        params = () if unsynced else (self.local.actor.module[0].params, self.local.critic[-1].module.params)
        self.local.central = self.syncs = [CentralSync(p, tau) for p in params]  # eqs. 8-9 after every local update
        self.M, self.scenario = specs[tg].size, env.scenario
        self._lm_norm = (env.world.center.view(1, 1, 3), env.world.half.view(1, 1, 3), float(env.cfg.v_max))
        self._scale = float(env.cfg.distance_scale)
        self.hidden = tuple(env.scenario.hidden_flags.get(tg, ()))
        self.others = [g.name for g in env.groups if g.mobile and g.name not in groups]
        ctx = env.scenario.global_context
        self.context = ctx if cfg.global_context and ctx in groups else None
        self.shared = tg in env.scenario.shared_reward
        self.one_to_one = env.scenario.unique_targets and self.M > 1  # one UAV per target: the Hungarian gap
        self._fake = env.fake_tensordict()
        self._prefix = "global/" if tg == "agents" else f"global_{tg}/"  # columns global/..., global_<group>/...
        obs, _, lm, _ = self._inputs(self._fake)  # the global network's input sizes
        self.global_net = PointerSeq2Seq(obs.shape[-1], lm.shape[-1], hidden=cfg.global_hidden,
                                         unique=env.scenario.unique_targets).to(device)
        self.opt_global = torch.optim.Adam(self.global_net.parameters(), lr=cfg.global_lr)
        self.elite = EliteEpisodeBuffer(cfg.elite_capacity, rank_key="rank", device=device, mode=cfg.memory)
        self.local.active = torch.zeros(self.M, dtype=torch.bool, device=device)  # slots any env of the round uses
        self.seen = torch.zeros(self.M, dtype=torch.bool, device=device)  # slots that were ever active

    def reward_key(self, group: str) -> str:
        return "flight_reward" if group == self.target_group else "reward"

    def loss_keys(self) -> list[str]:
        return super().loss_keys() + [f"{self._prefix}loss_nll"]

    def diag_keys(self) -> list[str]:
        keys = ["memory", "memory_weight"] + (["assign_ratio"] if self.one_to_one else [])
        if self.scenario.true_targets(self._fake, self.target_group) is not None:
            keys += ["assign_acc", "memory_acc"]
        return [self._prefix + k for k in keys]

    def begin_round(self, td: TensorDictBase) -> None:
        active = self.local.active = td.get((self.target_group, "mask")).any(0)
        new = active & ~self.seen
        if self.syncs and bool(new.any()) and bool(self.seen.any()):  # once per round; scale-up: start from θ_N
            for sync in self.syncs:
                sync.spawn(new)
        self.seen |= active

    def _inputs(self, td: TensorDictBase):
        tg = self.target_group
        obs = td.get((tg, "observation"))
        if self.context:  # the same side's per-slot knowledge (the speaker's goal colours)
            ctx = td.get((self.context, "observation"))
            obs = torch.cat([obs, ctx.reshape(*obs.shape[:2], -1)], -1)
        lm = landmark_features(td, *self._lm_norm, hidden=self.hidden)
        if self.others:
            lm = torch.cat([lm, other_uav_features(td, self.others, self._scale, self._lm_norm[2])], -1)
        return obs, td.get((tg, "mask")), lm, td.get(("landmarks", "mask"))

    @torch.no_grad()
    def choose_targets(self, td: TensorDictBase, explore: bool) -> torch.Tensor:
        if explore:  # sampled, each pick ε-uniform; greedy: decoded in every agent order, the best-scored kept
            return self.global_net.act(*self._inputs(td), epsilon=self.cfg.assign_epsilon)[0]
        return self.global_net.act_orders(*self._inputs(td))[0]

    def end_round(self, info: RoundInfo) -> dict[str, torch.Tensor]:
        """Alg. 1 lines 27–28: the round's episodes enter the elite memory M, then eq. 10 on M."""
        if info.decision is None:
            return {}
        obs, mask, lm, lm_mask = self._inputs(info.decision)
        truth = self.scenario.true_targets(info.decision, self.target_group)
        rank, weight = self._credit(info, mask)
        episodes = TensorDict({"observation": obs, "mask": mask, "landmarks": lm, "landmarks_mask": lm_mask,
                               "target": info.targets, "n_agents": mask.sum(-1), "rank": rank, "weight": weight},
                              batch_size=[obs.shape[0]])
        if truth is not None:
            episodes["truth"] = truth
        keep = weight.sum(-1) > 0  # an episode none of whose picks beat its group teaches nothing
        if self.slot_credit and self.cfg.memory != "best":
            episodes = episodes[keep]
        self.elite.extend(episodes)
        diag = self.diagnostics(info.decision, truth)  # before eq. 10: the greedy pick on layouts not yet fitted
        losses = []
        for scale in self.elite.scales:  # a handful of scales
            for _ in range(self.cfg.global_updates):
                b = self.elite.sample(self.cfg.global_batch, scale)
                nll = self.global_net.nll(b["observation"], b["mask"], b["landmarks"], b["landmarks_mask"],
                                          b["target"], weight=b.get("weight", None))
                self.opt_global.zero_grad(set_to_none=True)
                nll.backward()
                self.opt_global.step()
                losses.append(nll.detach())
        p = self._prefix
        out = {f"{p}memory": torch.tensor(float(len(self.elite))),
               f"{p}memory_weight": weight[keep].sum(-1).mean() if bool(keep.any()) else torch.tensor(0.0)}
        if losses:
            out[f"{p}loss_nll"] = torch.stack(losses).mean()
        return {**out, **diag}

    @torch.no_grad()
    def diagnostics(self, decision: TensorDictBase, truth: torch.Tensor | None) -> dict[str, torch.Tensor]:
        """This round's greedy assignment against the Hungarian optimum and the true targets (where defined)."""
        p, out = self._prefix, {}
        greedy = self.choose_targets(decision, explore=False)
        mask = decision.get((self.target_group, "mask"))
        if self.one_to_one:
            from ..assignment import decision_layout, ratio

            out[f"{p}assign_ratio"] = ratio(*decision_layout(decision, self.target_group), greedy).mean().float()
        if truth is not None:
            out[f"{p}assign_acc"] = ((greedy == truth) & mask).float().sum() / mask.sum().clamp_min(1)
            out[f"{p}memory_acc"] = self.memory_accuracy()
        return out

    def memory_accuracy(self) -> torch.Tensor:
        """Weighted fraction of the memory's labels that are the right landmark."""
        num = den = torch.tensor(0.0, device=self.device)
        for scale in self.elite.scales:
            m = self.elite.entries(scale)
            if m is not None and "truth" in m.keys():
                w = m["weight"] * m["mask"]
                num = num + (w * (m["target"] == m["truth"]).float()).sum()
                den = den + w.sum()
        return num / den.clamp_min(1e-8)

    def _credit(self, info: RoundInfo, mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(episode rank [B], per-slot weights [B, M]): `slot_weights` of each slot's task return (its flight return
        where the side shares one task reward, the same number in every slot), or the episode's return and 1s."""
        group = torch.arange(len(info.returns), device=info.returns.device) // self.start_group  # start states
        if self.slot_credit:
            signal = info.slot_flight if self.shared else info.slot_task
            weight = slot_weights(signal, mask, group, causal=self.scenario.unique_targets)
            return weight.sum(-1), weight
        rank = rank_values(info.returns.float(), self.cfg.rank, group if self.cfg.rank == "relative" else None)
        return rank, mask.float()

    def parameters(self) -> list[torch.Tensor]:
        central = [v for sync in self.syncs for v in sync.central.values(True, True)]
        return super().parameters() + list(self.global_net.parameters()) + central

    def state_dict(self) -> dict:
        return {**super().state_dict(), "central": [sync.central.clone() for sync in self.syncs],
                "global_net": self.global_net.state_dict(), "opt_global": self.opt_global.state_dict(),
                "elite": self.elite.state_dict(), "seen": self.seen.clone()}

    def load_state_dict(self, state: dict) -> None:
        super().load_state_dict(state)
        for sync, c in zip(self.syncs, state["central"]):
            sync.central.update_(c)
        self.global_net.load_state_dict(state["global_net"])
        self.opt_global.load_state_dict(state["opt_global"])
        self.elite.load_state_dict(state["elite"])
        self.seen = state["seen"].to(self.device)

    def load_policy(self, state: dict) -> None:
        """The acting part at any scale (evaluate, render): slots beyond the trained ones start from θ_N."""
        for g, lr in self.learners.items():
            stored = state["learners"][g]
            load_actor(lr, pad_slots(lr.loss.state_dict(), stored["loss"]), stored.get("policy_ema"))
        for sync, c in zip(self.syncs, state["central"]):
            sync.central.update_(c)
            sync.spawn(torch.arange(self.M, device=self.device) >= state["seen"].numel())  # beyond the trained slots
        try:
            self.global_net.load_state_dict(state["global_net"])
        except RuntimeError as e:
            raise ValueError(f"the global network's input sizes differ at this scale ({str(e).splitlines()[-1]})"
                             ) from None
        self.seen = torch.ones(self.M, dtype=torch.bool, device=self.device)
