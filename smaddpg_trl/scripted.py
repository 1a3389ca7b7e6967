"""Scripted controllers: a classical baseline, renders and smoke tests, and the RVO safety filter and teacher.

`ScriptedPolicy` assigns targets with the Hungarian algorithm (per env on the CPU: for evaluation, not training) and
flies each UAV straight at its target, avoiding others by a short-range repulsion (``avoid="repulse"``) or by
reciprocal velocity obstacles (``avoid="rvo"``, van den Berg et al. 2008) by sampling: each UAV scores candidate
velocities within one step's acceleration by ``|v − v_pref| + w / time-to-collision`` against each neighbour (its
group's UAVs reciprocally; obstacles and other groups as movers that do not avoid). Sampling vectorises over envs x
UAVs x candidates x neighbours, where RVO2-3D's binding runs one C++ simulator per scene."""

from __future__ import annotations

import math
import time

import numpy as np
import torch
from scipy.optimize import linear_sum_assignment
from tensordict import TensorDictBase

from .envs.env import UAVEnv
from .policy import Policy


def unit_ball(a: torch.Tensor) -> torch.Tensor:
    """A command [..., 3] clipped to the unit ball, as the env flies it (`UAVEnv` scales that ball to v_max)."""
    return a / a.norm(dim=-1, keepdim=True).clamp_min(1.0)


def straight_at(pos: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
    """The command [..., 3] that flies straight from ``pos`` at ``goal``, at full speed until the last 20 m."""
    to_goal = goal - pos
    d = to_goal.norm(dim=-1, keepdim=True)
    return to_goal / d.clamp_min(1e-6) * torch.clamp(d / 20.0, max=1.0)


def landmark_positions(td: TensorDictBase, idx: torch.Tensor) -> torch.Tensor:
    """The positions [B, n, 3] of the landmarks ``idx`` [B, n] (one per UAV) in ``td``."""
    return torch.gather(td["landmarks", "position"], 1, idx.unsqueeze(-1).expand(*idx.shape, 3))


def ttc_from_products(a: torch.Tensor, b: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
    """First t >= 0 at which a body at relative position d, approached at w, comes within a radius: the least root of
    ``a t² − 2 b t + c = 0``, ``a = |w|²``, ``b = d·w``, ``c = |d|² − radius²``; inf: never, 0: inside, closing."""
    disc = b * b - a * c
    t = (b - disc.clamp_min(0).sqrt()) / a.clamp_min(1e-9)
    inf = torch.full_like(t, float("inf"))
    t = torch.where((disc < 0) | (b <= 0) | (a < 1e-9), inf, t.clamp_min(0.0))
    return torch.where(c <= 0, torch.where(b > 0, torch.zeros_like(t), inf), t)


class ScriptedPolicy:
    AVOID = ("repulse", "rvo")

    def __init__(self, env: UAVEnv, repulse: float = 12.0, avoid: str = "repulse", candidates: int = 64,
                 margin: float = 1.0, weight: float = 10.0, horizon: float = 10.0):
        if avoid not in self.AVOID:
            raise ValueError(f"avoid must be one of {list(self.AVOID)}, got {avoid!r}")
        self.env, self.repulse, self.avoid = env, repulse, avoid
        self.assignment: torch.Tensor | None = None
        # candidate velocity changes (m/s): one step's acceleration, full and half, along ``candidates`` directions
        i = torch.arange(candidates, dtype=torch.float32) + 0.5  # spread evenly over the sphere (a Fibonacci lattice)
        z, phi = 1.0 - 2.0 * i / candidates, i * math.pi * (3.0 - math.sqrt(5.0))
        r = (1.0 - z * z).clamp_min(0).sqrt()
        dirs, c = torch.stack([r * torch.cos(phi), r * torch.sin(phi), z], -1).to(env.device), env.cfg
        self._dv = torch.cat([torch.zeros(1, 3, device=env.device), dirs, 0.5 * dirs]) * c.a_max * c.dt
        self.margin, self.weight, self.horizon = margin, weight, horizon

    def assign(self, td: TensorDictBase) -> torch.Tensor:
        """Hungarian assignment [B, M] of active agents to landmarks (min total distance; extra agents: the nearest)."""
        p, lm = td["agents", "position"].cpu().numpy(), td["landmarks", "position"].cpu().numpy()
        am, lmm = td["agents", "mask"].cpu().numpy(), td["landmarks", "mask"].cpu().numpy()
        out = np.zeros(am.shape, dtype=np.int64)
        for b in range(p.shape[0]):
            ia, il = np.flatnonzero(am[b]), np.flatnonzero(lmm[b])
            cost = np.linalg.norm(p[b][ia][:, None] - lm[b][il][None], axis=-1)  # [agents, landmarks]
            rows, cols = linear_sum_assignment(cost)
            out[b, ia[rows]] = il[cols]
            rest = np.setdiff1d(np.arange(len(ia)), rows)
            out[b, ia[rest]] = il[cost[rest].argmin(-1)] if len(rest) else out[b, ia[rest]]
        return torch.as_tensor(out, device=self.env.device)

    def _fly(self, pos, goal, others, others_mask):
        """Velocity command in [-1, 1]^3: toward the goal, away from anything too close."""
        rel = pos.unsqueeze(-2) - others.unsqueeze(-3)  # [B, n, m, 3]
        dist = rel.norm(dim=-1, keepdim=True)
        push = rel / dist.clamp_min(1e-6) * torch.clamp(1.0 - dist / self.repulse, min=0.0)
        push = (push * others_mask.unsqueeze(-2).unsqueeze(-1) * (dist > 1e-3)).sum(-2)  # mask [B, 1, m, 1]
        return unit_ball(straight_at(pos, goal) + 1.5 * push)

    def __call__(self, td: TensorDictBase) -> TensorDictBase:
        env, sc = self.env, self.env.scenario
        if self.assignment is None or (td["step_count"] == 0).any():
            self.assignment = sc.scripted_targets(env, td, self.assign)  # held for the episode
        kinds = ["agents", "obstacles"] + [g.name for g in env.groups[1:] if g.mobile]
        others, omask = (torch.cat([td[k, key] for k in kinds], 1) for key in ("position", "mask"))

        def fly(group: str, goal: torch.Tensor) -> torch.Tensor:
            """A mobile group's command toward ``goal`` [B, n, 3] with this policy's avoidance."""
            if self.avoid == "rvo":
                return self.rvo_command(td, straight_at(td[group, "position"], goal) * env.cfg.v_max, group)
            return self._fly(td[group, "position"], goal, others, omask.float())

        td["agents", "action"] = fly("agents", landmark_positions(td, self.assignment))
        td["agents", "target"] = self.assignment
        sc.scripted_others(env, td, fly)  # the scenario's other groups
        return td

    def rvo_command(self, td: TensorDictBase, v_pref: torch.Tensor, group: str = "agents") -> torch.Tensor:
        """The command in [-1, 1]^3 [B, n, 3] of ``group``'s UAVs: among v_pref [B, n, 3] (m/s) and the candidates
        within one step's acceleration of their velocity, the best by ``|v − v_pref| + w / ttc``."""
        env, cfg = self.env, self.env.cfg
        pos, vel, mask = td[group, "position"], td[group, "velocity"], td[group, "mask"]
        B, n, _ = pos.shape
        cand = torch.cat([v_pref.unsqueeze(-2), vel.unsqueeze(-2) + self._dv], -2)  # [B, n, K, 3]
        cand = cand * (cfg.v_max / cand.norm(dim=-1, keepdim=True).clamp_min(cfg.v_max))
        kinds = [group, "obstacles"] + [g.name for g in env.groups if g.mobile and g.name != group]
        radii, recip = [cfg.r_uav, cfg.r_adv] + [cfg.r_uav] * (len(kinds) - 2), [1.0] + [0.0] * (len(kinds) - 1)
        sizes = [td[k, "position"].shape[1] for k in kinds]
        p_o, v_o, m_o = (torch.cat([td[k, key] for k in kinds], 1) for key in ("position", "velocity", "mask"))
        rad, rec = (torch.cat([torch.full((k,), r) for k, r in zip(sizes, per)]).to(pos) for per in (radii, recip))
        rel = p_o.unsqueeze(1) - pos.unsqueeze(2)  # [B, n, m, 3]: neighbour j seen from UAV i
        live = m_o.unsqueeze(1) & mask.unsqueeze(-1)
        live[:, :, :n] &= ~torch.eye(n, dtype=torch.bool, device=pos.device)  # not itself
        # the relative velocity a candidate u implies, w = (1 + r) u − (r v_i + v_j): a reciprocal neighbour (r = 1)
        # takes half the change. |w|² and d·w from [B, n, K, m] products, not the [B, n, K, m, 3] tensor of every w
        sr = (1.0 + rec).view(1, 1, 1, -1)
        q = rec.view(1, 1, -1, 1) * vel.unsqueeze(2) + v_o.unsqueeze(1)  # [B, n, m, 3]
        uq, ud = cand @ q.transpose(-1, -2), cand @ rel.transpose(-1, -2)  # [B, n, K, m]
        a = sr * sr * (cand * cand).sum(-1, keepdim=True) - 2 * sr * uq + (q * q).sum(-1).unsqueeze(2)
        b = sr * ud - (rel * q).sum(-1).unsqueeze(2)
        c = (rel * rel).sum(-1).unsqueeze(2) - ((cfg.r_uav + rad + self.margin) ** 2).view(1, 1, 1, -1)
        tc = ttc_from_products(a, b, c).masked_fill(~live.unsqueeze(2), float("inf")).amin(-1)  # [B, n, K]
        risk = torch.where(tc < self.horizon, self.weight * cfg.v_max / tc.clamp_min(1e-3), torch.zeros_like(tc))
        cost = (cand - v_pref.unsqueeze(-2)).norm(dim=-1) + risk
        return torch.gather(cand, 2, cost.argmin(-1)[..., None, None].expand(B, n, 1, 3)).squeeze(2) / cfg.v_max


class SafetyFilter:
    """Any policy `loop.run_round` drives, its cooperators' commands (preferred velocities) through `rvo_command`."""

    def __init__(self, policy, **rvo_kw):
        self.policy, self.rvo = policy, ScriptedPolicy(policy.env, avoid="rvo", **rvo_kw)
        self.seconds, self.calls = 0.0, 0

    def __getattr__(self, name):
        return getattr(self.__dict__["policy"], name)

    rollout = Policy.rollout  # with this filter acting (the wrapped policy's own would act unfiltered)

    def filtered(self, td: TensorDictBase, a: torch.Tensor | None = None, group: str = "agents") -> torch.Tensor:
        """The mobile ``group``'s commands ``a`` [B, n, 3] (default: ``td``'s) through the filter."""
        a = td[group, "action"] if a is None else a
        return self.rvo.rvo_command(td, unit_ball(a) * self.policy.env.cfg.v_max, group)  # v_pref: what the env flies

    def act(self, td: TensorDictBase, t: int, targets, explore: bool):
        td, targets, decided = self.policy.act(td, t, targets, explore)
        t0 = time.perf_counter()
        td["agents", "action"] = self.filtered(td)
        self.seconds += time.perf_counter() - t0
        self.calls += 1
        return td, targets, decided


class Teacher(SafetyFilter):
    """The filter as a training teacher (``flight.teacher=rvo``): each step every UAV of a taught group gets a label
    ``(group, "teacher_action")``, the filtered `_preferred` command (``label``: a `flight.Label`), for its actor to
    imitate. The filtered command flies in the envs of ``teach`` [B] (whole start-state groups, so the elite memory
    compares rollouts flown alike), the policy's own elsewhere, so labels also cover the states the policy alone
    reaches (DAgger). ``label=None``: nothing imitates; the cooperators still fly filtered there, and pay ``cost``."""

    def __init__(self, policy, teach: torch.Tensor, label: str = "greedy", cost: float = 0.0, **rvo_kw):
        super().__init__(policy, **rvo_kw)
        self.teach, self.label, self.cost = teach.view(-1, 1, 1), label, float(cost)
        learners = {g: lr for a in policy.algos.values() for g, lr in a.learners.items()}
        # the cooperators always (the filter flies / costs their command), any other group that imitates
        self.actors = {g: lr.actor for g, lr in learners.items() if g == "agents" or getattr(lr, "teach", False)}

    def _preferred(self, td: TensorDictBase, g: str, actor) -> torch.Tensor:
        """The command [B, n, 3] a label filters: the actor's greedy one, straight at the observed goal landmark
        (``goal``: it points back after a dodge, which ``greedy`` never asks), or greedy inside the goal's arrival
        radius and straight outside (``return``). A group with no goal landmark gets the greedy label."""
        def greedy() -> torch.Tensor:
            with torch.no_grad():
                return actor(td.select(*actor.in_keys)).get((g, "action"))

        if self.label == "greedy" or (g, "assigned") not in td.keys(True):
            return greedy()
        straight = straight_at(td[g, "position"], landmark_positions(td, td[g, "assigned"]))
        return straight if self.label == "goal" else torch.where(td[g, "arrived"].unsqueeze(-1), greedy(), straight)

    def act(self, td: TensorDictBase, t: int, targets, explore: bool):
        td, targets, decided = self.policy.act(td, t, targets, explore)
        for g, actor in self.actors.items():
            flown, own = self.filtered(td, group=g), td[g, "action"]
            if self.label is not None:
                cmd = own if self.label == "executed" else self._preferred(td, g, actor)
                label = flown if self.label == "executed" else self.filtered(td, cmd, group=g)
                td[g, "teacher_action"] = label
                # where the filter changed the (clipped) command, for `Imitation.teacher_intervention_weight`
                td[g, "teacher_intervened"] = (label - unit_ball(cmd)).abs().amax(-1) > 1e-6
            if self.cost and g == "agents":  # how far the filter moves the policy's own command, 0 where it flies
                td[g, "intervention"] = (flown - unit_ball(own)).norm(dim=-1, keepdim=True).masked_fill(self.teach, 0.0)
            td[g, "action"] = torch.where(self.teach, flown, own)
        return td, targets, decided
