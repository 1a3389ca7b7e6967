"""`UAVEnv`: the batched 3D world as a TorchRL `EnvBase` (SPEC §2, contracts in SPEC §5).

One instance simulates ``num_envs`` independent envs on one device. Per-agent entries live under
their group (``"agents"``, ``"adversary"``, ``"speaker"``) with batch ``[B, group_size]``; the
``"agents"`` group has ``max_agents`` slots of which ``n_agents`` (per env, set at reset through the
``"n_agents"`` reset key) are active, flagged by ``("agents", "mask")``. Inactive slots carry zero
observation and zero reward and take no part in the physics.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from .config import WorldConfig
from .scenarios import Scenario
from .world import World


def _spec_like(x: torch.Tensor):
    if x.dtype == torch.bool:
        return Categorical(2, shape=x.shape, dtype=torch.bool, device=x.device)
    return Unbounded(shape=x.shape, dtype=x.dtype, device=x.device)


class UAVEnv(EnvBase):
    """Batched multi-UAV world; build it with `smaddpg_trl.envs.make_env`."""

    batch_locked = True

    def __init__(self, scenario: Scenario, cfg: WorldConfig, num_envs: int, n_agents: int,
                 device: str | torch.device = "cpu", seed: int = 0):
        super().__init__(device=device, batch_size=torch.Size([num_envs]))
        self.cfg, self.scenario, self.M = cfg, scenario, scenario.M
        self.groups = scenario.groups()
        if self.groups[0].name != "agents":
            raise ValueError("the first group of a scenario must be 'agents'")
        self.dt = cfg.dt
        self.gen = torch.Generator(device=self.device)
        self.gen.manual_seed(seed)
        B, dev = num_envs, self.device
        uav_groups = [g for g in self.groups if g.mobile]
        self.world = World(cfg, B, sum(g.size for g in uav_groups), cfg.max_obstacles,
                           scenario.n_landmarks(), dev, self.gen)
        start, self.group_slice = 0, {}
        for g in uav_groups:
            self.group_slice[g.name] = slice(start, start + g.size)
            start += g.size
        self.n_agents = torch.full((B,), n_agents, dtype=torch.long, device=dev)
        self.assigned = torch.full((B, self.M), -1, dtype=torch.long, device=dev)
        self.state: dict[str, torch.Tensor] = {}
        self._layout(torch.ones(B, dtype=torch.bool, device=dev))
        self._make_specs(self._observe(torch.zeros(B, self.M, 1, device=dev)))

    # ------------------------------------------------------------------ specs
    def _make_specs(self, sample: TensorDictBase) -> None:
        B, M, L, O = self.batch_size[0], self.M, self.world.L, self.world.O
        dev = self.device

        def group_obs(g):
            spec = {"observation": Unbounded((B, g.size, g.obs_dim), device=dev),
                    "mask": Categorical(2, (B, g.size), dtype=torch.bool, device=dev)}
            if g.mobile:
                spec["position"] = Unbounded((B, g.size, 3), device=dev)
                spec["velocity"] = Unbounded((B, g.size, 3), device=dev)
            if g.name == "agents":
                spec["assigned"] = Categorical(L, (B, M), dtype=torch.long, device=dev)
                spec["arrived"] = Categorical(2, (B, M), dtype=torch.bool, device=dev)
                spec["flight_reward"] = Unbounded((B, M, 1), device=dev)
            return Composite(spec, shape=(B, g.size), device=dev)

        obs = {g.name: group_obs(g) for g in self.groups}
        lm = {"position": Unbounded((B, L, 3), device=dev),
              "mask": Categorical(2, (B, L), dtype=torch.bool, device=dev)}
        lm.update({k: _spec_like(sample["landmarks", k]) for k in sample["landmarks"].keys()
                   if k not in lm})
        obs["landmarks"] = Composite(lm, shape=(B, L), device=dev)
        obs["obstacles"] = Composite(
            {"position": Unbounded((B, O, 3), device=dev), "velocity": Unbounded((B, O, 3), device=dev),
             "mask": Categorical(2, (B, O), dtype=torch.bool, device=dev)}, shape=(B, O), device=dev)
        obs["n_agents"] = Bounded(1, M, (B,), dtype=torch.long, device=dev)
        obs["step_count"] = Bounded(0, self.cfg.max_steps, (B, 1), dtype=torch.long, device=dev)
        for k in self._info_keys:
            obs[k] = Unbounded((B, 1), device=dev)
        self.full_observation_spec = Composite(obs, shape=(B,), device=dev)

        act = {}
        for g in self.groups:
            a = {"action": Bounded(-1.0, 1.0, (B, g.size, g.action_dim), device=dev)}
            if g.name == "agents":
                a["target"] = Categorical(L, (B, M), dtype=torch.long, device=dev)
            act[g.name] = Composite(a, shape=(B, g.size), device=dev)
        self.full_action_spec = Composite(act, shape=(B,), device=dev)
        self.full_reward_spec = Composite(
            {g.name: Composite({"reward": Unbounded((B, g.size, 1), device=dev)}, shape=(B, g.size), device=dev)
             for g in self.groups}, shape=(B,), device=dev)
        done = {k: Categorical(2, (B, 1), dtype=torch.bool, device=dev) for k in ("done", "terminated", "truncated")}
        self.full_done_spec = Composite(done, shape=(B,), device=dev)

    # ------------------------------------------------------------------ internals
    def _counts_to_active(self) -> torch.Tensor:
        w, dev = self.world, self.device
        parts = []
        for g in self.groups:
            if not g.mobile:
                continue
            if g.name == "agents":
                parts.append(torch.arange(g.size, device=dev) < self.n_agents.unsqueeze(-1))
            else:
                parts.append(torch.ones(w.B, g.size, dtype=torch.bool, device=dev))
        parts.append((torch.arange(w.O, device=dev) < self.cfg.n_obstacles).expand(w.B, w.O))
        n_lm = self.scenario.landmark_count(self.n_agents)
        parts.append(torch.arange(w.L, device=dev) < n_lm.unsqueeze(-1))
        return torch.cat(parts, dim=1)

    def _layout(self, mask: torch.Tensor) -> None:
        pos, state = self.scenario.reset(self.world, self.n_agents)
        self.world.reset(mask, pos, self._counts_to_active())
        for k, v in state.items():
            old = self.state.get(k)
            m = mask.view(-1, *([1] * (v.ndim - 1)))
            self.state[k] = v if old is None else torch.where(m, v, old)
        self.assigned = torch.where(mask.unsqueeze(-1), -1, self.assigned)

    def _goal_idx(self) -> torch.Tensor:
        """Landmark each agent flies to: its assignment if that landmark is active, else the nearest."""
        w = self.world
        d = w.d_ul[:, : self.M]
        nearest = d.argmin(-1)
        lm_act = w.active[:, w.landmarks]
        valid = (self.assigned >= 0) & torch.gather(lm_act, 1, self.assigned.clamp_min(0))
        return torch.where(valid, self.assigned, nearest)

    def _observe(self, flight_reward: torch.Tensor, rewards: dict | None = None) -> TensorDictBase:
        w, sc, B, M = self.world, self.scenario, self.batch_size[0], self.M
        goal_idx = self._goal_idx()
        obs = sc.observe(w, self.state, goal_idx)
        info = sc.info(w, self.state, goal_idx)
        self._info_keys = list(info)
        out = {}
        for g in self.groups:
            if g.mobile:
                sl = self.group_slice[g.name]
                mask = w.active[:, sl]
            else:
                mask = torch.ones(B, g.size, dtype=torch.bool, device=self.device)
            grp = {"observation": obs[g.name] * mask.unsqueeze(-1), "mask": mask}
            if g.mobile:
                grp["position"], grp["velocity"] = w.pos[:, sl], w.vel[:, sl]
            if g.name == "agents":
                _, d = sc.agent_goal(w, goal_idx)
                grp["assigned"] = goal_idx
                grp["arrived"] = (d <= self.cfg.d_aim) & mask
                grp["flight_reward"] = flight_reward
            if rewards is not None:
                grp["reward"] = (rewards[g.name] * mask).unsqueeze(-1)
            out[g.name] = TensorDict(grp, batch_size=(B, g.size), device=self.device)
        lm_sl, ob_sl = w.landmarks, w.obstacles
        out["landmarks"] = TensorDict(
            {"position": w.pos[:, lm_sl], "mask": w.active[:, lm_sl], **sc.landmark_flags(w, self.state)},
            batch_size=(B, w.L), device=self.device)
        out["obstacles"] = TensorDict(
            {"position": w.pos[:, ob_sl], "velocity": w.vel[:, ob_sl], "mask": w.active[:, ob_sl]},
            batch_size=(B, w.O), device=self.device)
        out["n_agents"] = self.n_agents.clone()
        out["step_count"] = w.steps.unsqueeze(-1).clone()
        out.update(info)
        truncated = (w.steps >= self.cfg.max_steps).unsqueeze(-1)
        out["truncated"] = truncated
        out["done"] = truncated.clone()
        out["terminated"] = torch.zeros_like(truncated)
        return TensorDict(out, batch_size=(B,), device=self.device)

    # ------------------------------------------------------------------ validation
    def _check_actions(self, td: TensorDictBase) -> dict[str, torch.Tensor]:
        B = self.batch_size[0]
        actions = {}
        for g in self.groups:
            a = td.get((g.name, "action"), None)
            if a is None:
                raise ValueError(f"missing action ({g.name!r}, 'action'): expected a float tensor of shape "
                                 f"[{B}, {g.size}, {g.action_dim}] in [-1, 1]")
            if tuple(a.shape) != (B, g.size, g.action_dim):
                raise ValueError(f"({g.name!r}, 'action') has shape {list(a.shape)}, expected "
                                 f"[{B}, {g.size}, {g.action_dim}]")
            actions[g.name] = a.to(torch.float32)
        target = td.get(("agents", "target"), None)
        if target is not None and tuple(target.shape) != (B, self.M):
            raise ValueError(f"('agents', 'target') has shape {list(target.shape)}, expected [{B}, {self.M}]")
        if self.cfg.validate_actions:
            bad = torch.stack([~torch.isfinite(a).all() for a in actions.values()])
            if target is not None:
                bad = torch.cat([bad, ((target < 0) | (target >= self.world.L)).any().view(1)])
            if bad.any():  # one host sync per step; disable with validate_actions=False
                names = [f"({g.name!r}, 'action') holds NaN or Inf" for g, b in zip(self.groups, bad) if b]
                if target is not None and bad[-1]:
                    names.append(f"('agents', 'target') must be in [0, {self.world.L - 1}]")
                raise ValueError("invalid action: " + "; ".join(names))
        return actions, target

    # ------------------------------------------------------------------ EnvBase API
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        B, dev = self.batch_size[0], self.device
        mask = None if tensordict is None else tensordict.get("_reset", None)
        mask = torch.ones(B, dtype=torch.bool, device=dev) if mask is None else mask.reshape(B).to(dev)
        req = None if tensordict is None else tensordict.get("n_agents", None)
        if req is not None:
            req = torch.as_tensor(req, device=dev)
            if req.shape != (B,):
                raise ValueError(f"reset key 'n_agents' must have shape [{B}], got {list(req.shape)}")
            if req.dtype.is_floating_point or ((req < 1) | (req > self.M)).any():
                raise ValueError(f"reset key 'n_agents' must hold integers in [1, max_agents={self.M}], "
                                 f"got {req.tolist()[:8]}")
            self.n_agents = torch.where(mask, req.long(), self.n_agents)
        self._layout(mask)
        return self._observe(torch.zeros(B, self.M, 1, device=dev))

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        actions, target = self._check_actions(tensordict)
        if target is not None:
            self.assigned = target.to(self.device, torch.long)
        self.scenario.extra_commands(self.world, self.state, actions)
        w = self.world
        cmd = torch.cat([actions[g.name] for g in self.groups if g.mobile], dim=1)
        cmd = cmd * (self.cfg.v_max / torch.linalg.vector_norm(cmd, dim=-1, keepdim=True).clamp_min(1.0))
        w.step(cmd)
        goal_idx = self._goal_idx()
        rewards = self.scenario.rewards(w, self.state, goal_idx)
        _, d = self.scenario.agent_goal(w, goal_idx)
        flight = (w.flight_reward(slice(0, self.M), d) * w.active[:, : self.M]).unsqueeze(-1)
        return self._observe(flight, rewards)

    def _set_seed(self, seed: int | None) -> None:
        self.gen.manual_seed(int(seed) if seed is not None else 0)
