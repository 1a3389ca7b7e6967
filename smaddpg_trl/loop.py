"""Alg. 1 of the paper as code: one round of B parallel episodes (lines 6-31 for B values of e at once).

    line 7      for t in 0 … S_max − 1
    lines 8-10    observations → the local actors' A^ddpg; at the side's assign step the global
                  network's A^seq (each UAV's target), held for the episode            `Policy.act`
    lines 11-13   execute, receive rewards and new observations                        `env.step`
    line 14       store the transition in D                                            `Learner.store`
    line 15       keep (O^seq, A^seq) of the assign step; R^seq is summed by RoundStats
    lines 16-21   per agent: sample from D, critic and actor updates (DDPG)            `GroupLearner.update`
    lines 22-25   target nets; SMADDPG's two-way central sync θ_i ↔ θ_N (eqs. 8-9)   (the same function)
    lines 27-30   elite memory by R^seq, then eq. 10 on the global network             `Algorithm.end_round`

Not TorchRL's `Collector`: every episode lasts S_max steps, so a round is B synchronous episodes from one batched reset,
and a collector would add a per-step pass and split rounds at frame counts, not episode boundaries. The comments give
Alg. 1's line numbers; `RoundStats` keeps the books; ``learner=None`` runs a trained `Policy`."""

from __future__ import annotations

from time import perf_counter as clock
from typing import Protocol

import torch
from tensordict import TensorDict, TensorDictBase

from .algos import RoundInfo
from .metrics import SAFETY_SUMS, SECTIONS


class Learner(Protocol):
    """What `run_round` drives while training (the `Trainer`): ``start_group`` K > 1 runs each start state K times
    (the rollouts the elite ranking compares); `store` keeps a transition (line 14); `warm`: enough are stored to
    update; `update`: one local update of every learner (lines 16-25), the detached losses by name."""

    start_group: int
    updates_per_step: int

    def store(self, td: TensorDictBase) -> None: ...

    def warm(self) -> bool: ...

    def update(self) -> dict[str, torch.Tensor]: ...


class RoundStats:
    """One round's bookkeeping: per env the team's return and safety record, per target-group slot the task and flight
    returns (SMADDPG's R^seq), mean local losses, section times; ``path`` (evaluation): the path flown to arrival."""

    def __init__(self, td: TensorDictBase, target_groups: set[str], lead: str, info: tuple = (), path: bool = True):
        self.lead, self.info = lead, info  # the scenario's lead group and declared info keys
        self.mask = td.get((lead, "mask")).float()
        self.n_active = self.mask.sum(-1).clamp_min(1.0)
        B, dev = self.mask.shape[0], td.device
        self.ret, self.collisions = torch.zeros(B, device=dev), torch.zeros(B, device=dev)  # per env, summed
        self.safety = {k: torch.zeros(B, device=dev) for k in SAFETY_SUMS}
        self.min_separation = torch.full((B,), float("inf"), device=dev)
        self.pos = td.get((lead, "position")) if path else None  # the path flown until arrival, m a UAV
        self.path = torch.zeros(B, device=dev)
        self.flying = self.mask * (1.0 - td.get((lead, "arrived")).float()) if path else None
        self.slot_task = {g: torch.zeros(td.get((g, "mask")).shape, device=dev) for g in target_groups}
        self.slot_flight = {g: torch.zeros_like(v) for g, v in self.slot_task.items()}
        self.losses: dict[str, torch.Tensor] = {}
        self.updates = 0
        self.time = dict.fromkeys(SECTIONS, 0.0)
        self._t = clock()

    def lap(self, section: str) -> None:
        """Charge the time since the previous lap to ``section``."""
        now = clock()
        self.time[section] += now - self._t
        self._t = now

    def step(self, nxt: TensorDictBase) -> None:
        self.ret += (nxt.get((self.lead, "reward")).squeeze(-1) * self.mask).sum(-1) / self.n_active
        self.collisions += nxt.get("collisions").squeeze(-1)
        for k, v in self.safety.items():
            v += nxt.get(k).squeeze(-1)
        self.min_separation = torch.minimum(self.min_separation, nxt.get("min_separation").squeeze(-1))
        if self.pos is not None:
            pos = nxt.get((self.lead, "position"))
            self.path += ((pos - self.pos).norm(dim=-1) * self.flying).sum(-1) / self.n_active
            self.pos, self.flying = pos, self.flying * (1.0 - nxt.get((self.lead, "arrived")).float())
        for g in self.slot_task:
            self.slot_task[g] += nxt.get((g, "reward")).squeeze(-1)
            self.slot_flight[g] += nxt.get((g, "flight_reward")).squeeze(-1)

    def add_losses(self, losses: dict[str, torch.Tensor]) -> None:
        for k, v in losses.items():
            self.losses[k] = self.losses[k] + v if k in self.losses else v

    def round_info(self, td: TensorDictBase, g: str, decision, targets, n_agents) -> RoundInfo:
        """What a side's `end_round` gets: its decision, targets and its own group's returns."""
        gm = td.get((g, "mask")).float()
        return RoundInfo(decision=decision, targets=targets,
                         returns=(self.slot_task[g] * gm).sum(-1) / gm.sum(-1).clamp_min(1.0), n_agents=n_agents,
                         slot_task=self.slot_task[g], slot_flight=self.slot_flight[g])

    def result(self, td: TensorDictBase, n_agents, start, decisions) -> dict:
        arrived = (td.get((self.lead, "arrived")).float() * self.mask).sum(-1) / self.n_active  # at their targets
        success = td.get("success").squeeze(-1)
        out = {"n_agents": n_agents.float(), "reward": self.ret, "success": success, "arrived": arrived,
               # collision_free: success with no real contact at any step (a single contact step spoils the episode)
               "collisions": self.collisions, "collision_free": success * (self.collisions == 0).float(),
               "collision_free_agents": success * (self.safety["collisions_agents"] == 0).float(), **self.safety,
               "min_separation": self.min_separation, "updates": self.updates,
               "losses": {k: v / max(self.updates, 1) for k, v in self.losses.items()}, "time": self.time}
        out.update({k.name: td.get(k.name).squeeze(-1) for k in self.info})  # the scenario's diagnostics, final values
        if self.pos is not None:
            out["path_length"] = self.path
        out["start"], out["decisions"] = start, decisions  # the layouts and what each side decided (evaluate)
        return out


def run_round(env, policy, n_agents: torch.Tensor, *, explore: bool, learner: Learner | None = None) -> dict:
    """One round of Alg. 1 over ``env``'s B envs at the scales ``n_agents`` [B]; without ``learner`` it only acts."""
    B, dev = env.batch_size[0], env.device
    n_agents = n_agents.to(dev)
    td = env.reset(TensorDict({"n_agents": n_agents}, batch_size=[B], device=dev))
    K = learner.start_group if learner is not None else 1
    if K > 1:  # K rollouts of each start state: the elite ranking compares slots within a group
        td = env.copy_start((torch.arange(B, device=dev) // K) * K)
        n_agents = td.get((env.scenario.lead, "mask")).sum(-1)
    start = td
    for a in policy.algos.values():
        a.begin_round(td)  # UAVs that appear start from the central parameters θ_N (SPEC §3)
    stats = RoundStats(td, policy.target_groups, env.scenario.lead, env.scenario.info_keys, path=learner is None)
    targets: dict = {}
    decisions: dict[str, TensorDictBase] = {}
    stats.lap("env")  # the reset and the start-state copies
    for t in range(env.cfg.max_steps):  # line 7
        td, targets, decided = policy.act(td, t, targets, explore)  # lines 8-10
        for name in decided:
            decisions[name] = td.clone()  # line 15: (O^seq, A^seq), what the side's global network saw
        stats.lap("act")
        td = env.step(td)  # lines 11-13
        stats.step(td.get("next"))
        stats.lap("env")
        if learner is not None:
            learner.store(td)  # line 14
            stats.lap("store")
            if learner.warm():
                for _ in range(learner.updates_per_step):
                    stats.add_losses(learner.update())  # lines 16-25, every side
                    stats.updates += 1
                stats.lap("update")
        td = td.get("next")
    out = stats.result(td, n_agents, start, decisions)
    if learner is not None:
        for name, a in policy.algos.items():  # lines 27-30: elite memory by R^seq, eq. 10
            if a.target_group is not None:
                info = stats.round_info(td, a.target_group, decisions.get(name), targets.get(name), n_agents)
                out["losses"].update(a.end_round(info))
        stats.lap("global")
    return out
