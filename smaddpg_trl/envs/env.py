"""`UAVEnv`: the batched 3D world as a TorchRL `EnvBase` (SPEC §2, contracts in SPEC §5).

Per-agent entries live under their group (``"agents"``, ``"adversary"``, ``"speaker"``), batch ``[B, group_size]``;
of the ``max_agents`` slots of ``"agents"``, ``n_agents`` per env (the ``"n_agents"`` reset key) are active, flagged by
``("agents", "mask")``. Inactive slots carry zero observation and reward and take no part in the physics."""

from __future__ import annotations

import dataclasses
import itertools
import warnings

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from . import inputs
from .config import WorldConfig
from .scenarios import Scenario
from .world import World


class UAVEnv(EnvBase):
    """Batched multi-UAV world; build it with `smaddpg_trl.envs.make_env`."""

    batch_locked = True

    def __init__(self, scenario: Scenario, cfg: WorldConfig, num_envs: int, n_agents: int,
                 device: str | torch.device = "cpu", seed: int = 0, compile_physics: bool | dict = False):
        super().__init__(device=device, batch_size=torch.Size([num_envs]))
        self.cfg, self.scenario, self.M = cfg, scenario, scenario.M
        self.groups = scenario.groups()
        if self.groups[0].name != scenario.lead:  # the lead group's slots are the scale (n_agents, the mask)
            raise ValueError(f"the first group of a scenario must be its lead group {scenario.lead!r}")
        self.dt = cfg.dt
        self.gen = torch.Generator(device=self.device).manual_seed(seed)
        B, dev = num_envs, self.device
        uav_groups = [g for g in self.groups if g.mobile]
        self.world = World(cfg, B, sum(g.size for g in uav_groups), cfg.obstacle_capacity,
                           scenario.n_landmarks(), dev, self.gen, compiled=bool(compile_physics))
        ends = itertools.accumulate(g.size for g in uav_groups)
        self.group_slice = {g.name: slice(end - g.size, end) for g, end in zip(uav_groups, ends)}
        self.n_agents = torch.full((B,), n_agents, dtype=torch.long, device=dev)
        self.n_obstacles = torch.full((B,), cfg.n_obstacles, dtype=torch.long, device=dev)
        self.n_landmarks = torch.zeros(B, dtype=torch.long, device=dev)  # 0: the scenario's rule
        # every UAV's landmark [U, B] (-1: none yet, the nearest is flown to), batch-last as the step reads it
        self._assigned = torch.full((self.world.U, B), -1, dtype=torch.long, device=dev)
        self.state: dict[str, torch.Tensor] = {}
        self._layout(torch.ones(B, dtype=torch.bool, device=dev))
        self.world.warm()
        self._make_specs(self._pack(self._outputs()))
        # torch.compile fuses a step's small ops into one kernel; the C++ wrapper trims the Python side of calling it
        self._compiled, self._warm = bool(compile_physics), {}
        self._step_fn = self._core_step
        if compile_physics:
            options = dict(compile_physics) if isinstance(compile_physics, dict) else (
                {"cpp_wrapper": True} if self.device.type == "cpu" else {})
            self._step_fn = torch.compile(self._fused_step, dynamic=False, options=options)

    def _make_specs(self, sample: TensorDictBase) -> None:
        B, L, O, dev = self.batch_size[0], self.world.L, self.world.O, self.device

        def flags(*shape: int, n: int = 2, dtype=torch.bool) -> Categorical:
            return Categorical(n, (B, *shape), dtype=dtype, device=dev)

        def bodies(n: int) -> dict:
            return {"position": Unbounded((B, n, 3), device=dev), "velocity": Unbounded((B, n, 3), device=dev)}

        obs, act, reward = {}, {}, {}
        for g in self.groups:
            spec = {"observation": Unbounded((B, g.size, g.obs_dim), device=dev), "mask": flags(g.size)}
            a = {"action": Bounded(-1.0, 1.0, (B, g.size, g.action_dim), device=dev)}
            if g.mobile:
                spec.update(bodies(g.size))
            if g.personality:
                spec.update(assigned=flags(g.size, n=L, dtype=torch.long), arrived=flags(g.size),
                            flight_reward=Unbounded((B, g.size, 1), device=dev))
                a["target"] = flags(g.size, n=L, dtype=torch.long)
            for key, size, f in g.sets:
                spec[key] = Unbounded((B, g.size, size, f), device=dev)
            group = dict(shape=(B, g.size), device=dev)
            obs[g.name], act[g.name] = Composite(spec, **group), Composite(a, **group)
            reward[g.name] = Composite({"reward": Unbounded((B, g.size, 1), device=dev)}, **group)
        lm = {**bodies(L), "mask": flags(L)}
        for k, x in sample["landmarks"].items():  # and the scenario's landmark flags
            if k not in lm:
                lm[k] = flags(*x.shape[1:]) if x.dtype == torch.bool else Unbounded(x.shape, dtype=x.dtype, device=dev)
        obs["landmarks"] = Composite(lm, shape=(B, L), device=dev)
        obs["obstacles"] = Composite({**bodies(O), "mask": flags(O)}, shape=(B, O), device=dev)
        obs["step_count"] = Bounded(0, self.cfg.max_steps, (B, 1), dtype=torch.long, device=dev)
        obs.update({k: Unbounded((B, 1), device=dev) for k in self._info_keys})
        self.full_observation_spec = Composite(obs, shape=(B,), device=dev)
        self.full_action_spec = Composite(act, shape=(B,), device=dev)
        self.full_reward_spec = Composite(reward, shape=(B,), device=dev)
        done = {k: flags(1) for k in ("done", "terminated", "truncated")}
        self.full_done_spec = Composite(done, shape=(B,), device=dev)

    def _counts_to_active(self) -> torch.Tensor:
        """[B, E] bool: the first ``n_agents`` lead slots, every other UAV, the first n obstacles and landmarks."""
        w, dev = self.world, self.device
        parts = [torch.arange(g.size, device=dev) < self.n_agents.unsqueeze(-1) if g.name == self.scenario.lead
                 else torch.ones(w.B, g.size, dtype=torch.bool, device=dev) for g in self.groups if g.mobile]
        parts.append(torch.arange(w.O, device=dev) < self.n_obstacles.unsqueeze(-1))
        parts.append(torch.arange(w.L, device=dev) < self._landmark_count().unsqueeze(-1))
        return torch.cat(parts, dim=1)

    def _landmark_count(self) -> torch.Tensor:
        """Active landmarks per env: the reset request where one was made, else the scenario's rule."""
        return torch.where(self.n_landmarks > 0, self.n_landmarks, self.scenario.landmark_count(self.n_agents))

    def _layout(self, mask: torch.Tensor) -> None:
        pos, state = self.scenario.reset(self.world, self.n_agents, self._landmark_count())
        self.world.reset(mask, pos, self._counts_to_active())
        for k, v in state.items():  # scenario state has the env batch as its last dim
            self.state[k] = torch.where(mask, v, self.state[k]) if k in self.state else v
        self._assigned = torch.where(mask, -1, self._assigned)

    def _outputs(self, rewards: bool = False, fused: bool = False) -> dict:
        """Every output of a reset/step as a flat dict keyed by nested keys; ``fused``: without the reset-only ones."""
        w, sc, B, assigned = self.world, self.scenario, self.batch_size[0], self._assigned
        # the landmark each UAV flies to [U, B]: its assignment if that landmark is active, else the nearest
        valid = (assigned >= 0) & (w.pick(w.act[w.landmarks], assigned.clamp_min(0)) > 0.5)
        goal_idx = torch.where(valid, assigned, w.nearest_landmark())
        goal_vec = w.vec_to(w.uav, w.landmarks, goal_idx)  # [3, U, B]
        goal_dist = (goal_vec * goal_vec).sum(0).sqrt()
        obs = sc.observe(w, self.state, goal_vec)
        info = sc.info(w, self.state)
        self._info_keys = list(info)
        if rewards:
            rewards = sc.rewards(w, self.state, goal_dist)
            flight = w.flight_reward(w.uav, goal_dist)
        else:  # reset: no reward entries, a zero flight reward (it is an observation key)
            flight = torch.zeros(w.U, B, device=self.device)
        out = {k: v.contiguous() for k, v in sc.observe_sets(w, self.state).items()}  # replay storage copies the layout
        episode: dict = {}  # what only a reset (or a start copy) changes (see below)
        # positions and velocities: batch-first *views* of the world's [3, n, B] tensors (each step replaces them)
        pos, vel = w.p.permute(2, 1, 0), w.v.permute(2, 1, 0)
        for g in self.groups:
            if g.mobile:
                sl = self.group_slice[g.name]
                mask = w.act[sl]  # [n, B]
                out[g.name, "position"], out[g.name, "velocity"] = pos[:, sl], vel[:, sl]
            elif g.mask_like is not None:
                mask = w.act[self.group_slice[g.mask_like]]
            else:
                mask = torch.ones(g.size, B, device=self.device)
            # mask in the feature-first layout, then a transposed *view* [B, n, f] (a copy is slow in the compiled step)
            out[g.name, "observation"] = (obs[g.name] if g.obs_masked else obs[g.name] * mask).permute(2, 1, 0)
            if not fused:
                episode[g.name, "mask"] = (mask > 0.5).T
            if rewards:
                out[g.name, "reward"] = (rewards[g.name] * mask).T.unsqueeze(-1)
            if g.personality:
                out[g.name, "assigned"] = goal_idx[sl].T
                out[g.name, "arrived"] = ((goal_dist[sl] <= self.cfg.d_aim) & (mask > 0.5)).T
                out[g.name, "flight_reward"] = (flight[sl] * mask).T.unsqueeze(-1)
        for name, sl in (("landmarks", w.landmarks), ("obstacles", w.obstacles)):
            out[name, "position"], out[name, "velocity"] = pos[:, sl], vel[:, sl]
            if not fused:
                episode[name, "mask"] = (w.act[sl] > 0.5).T
        if not fused:
            # active slots and landmark flags change only at a reset: the compiled step leaves them to `_step`
            episode.update({("landmarks", k): v for k, v in sc.landmark_flags(w, self.state).items()})
            if not rewards:
                self._episode_outputs = {k: v.clone() for k, v in episode.items()}
            out.update(episode)
        out["step_count"] = w.steps.unsqueeze(-1).clone()
        out.update({k: v.T for k, v in info.items()})
        truncated = (w.steps >= self.cfg.max_steps).unsqueeze(-1)
        out["truncated"], out["done"], out["terminated"] = truncated, truncated.clone(), torch.zeros_like(truncated)
        return out

    def _pack(self, flat: dict) -> TensorDictBase:
        """Flat dict -> nested TensorDict with group batch sizes (no per-key validation)."""
        B = self.batch_size[0]
        nested: dict = {}
        for k, v in flat.items():
            if isinstance(k, tuple):
                nested.setdefault(k[0], {})[k[1]] = v
            else:
                nested[k] = v
        for g, d in nested.items():
            if isinstance(d, dict):
                n = next(iter(d.values())).shape[1]
                nested[g] = TensorDict._new_unsafe(d, batch_size=torch.Size([B, n]), device=self.device)
        return TensorDict._new_unsafe(nested, batch_size=self.batch_size, device=self.device)

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        B, dev = self.batch_size[0], self.device
        mask = None if tensordict is None else tensordict.get("_reset", None)
        mask = torch.ones(B, dtype=torch.bool, device=dev) if mask is None else mask.reshape(B).to(dev)
        limits = {"n_agents": (1, self.M, "max_agents"), "n_landmarks": (1, self.world.L, "landmark capacity"),
                  "n_obstacles": (0, self.world.O, "obstacle capacity")}
        for key, (lo, hi, name) in limits.items():  # the active counts of this episode, per env
            req = None if tensordict is None else tensordict.get(key, None)
            if req is None:
                continue
            req = torch.as_tensor(req, device=dev)
            if req.shape != (B,):
                raise ValueError(f"reset key {key!r} must have shape [{B}], got {list(req.shape)}")
            if req.dtype.is_floating_point or req.dtype == torch.bool or ((req < lo) | (req > hi)).any():
                raise ValueError(f"reset key {key!r} must hold integers in [{lo}, {name}={hi}], "
                                 f"got {req.tolist()[:8]}")
            setattr(self, key, torch.where(mask, req.long(), getattr(self, key)))
        self._layout(mask)
        return self._pack(self._outputs())

    def copy_start(self, src: torch.Tensor) -> TensorDictBase:
        """Give env j the state of env ``src[j]`` (int64 [B]) and return the new observation: right after a reset, K
        rollouts of one start state (POMO-style baselines for the elite ranking, SPEC §3; obstacles move alike)."""
        src = torch.as_tensor(src, device=self.device).long()
        if src.shape != self.batch_size or ((src < 0) | (src >= self.batch_size[0])).any():
            raise ValueError(f"src must hold {self.batch_size[0]} env indices in [0, {self.batch_size[0] - 1}]")
        w = self.world
        for name in ("p", "v", "wp", "act", "steps", "noise_seed"):  # world tensors are batch-last
            setattr(w, name, getattr(w, name).index_select(-1, src))
        w.geometry()
        self.state = {k: v.index_select(-1, src) for k, v in self.state.items()}
        for k in ("n_agents", "n_obstacles", "n_landmarks", "_assigned"):
            setattr(self, k, getattr(self, k).index_select(-1, src))
        return self._pack(self._outputs())

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        screen = self._compiled and self.cfg.validate_actions  # the compiled step checks its inputs itself
        actions, targets = inputs.check(self, tensordict, values=not screen)
        kind = tuple(targets)  # the input layouts the compiled step sees (which groups sent targets): a graph each
        # no gradient; one grad mode also means one graph for a trainer's loop and a Collector (Dynamo guards it)
        with torch.no_grad():
            flat = None
            # (to undo a step its screen found invalid: the step rebinds the world's and env's tensors, writes none)
            before = (dict(self.world.__dict__), self._assigned, dict(self.state)) if screen else None
            if self._compiled and self._warm.get(kind, 0) >= 2:
                # every graph exists once its layout has been seen: skip guards that re-check what never changes
                try:
                    with torch.compiler.set_stance(skip_guard_eval_unsafe=True):
                        flat = self._step_fn(actions, targets, screen)
                except RuntimeError as e:  # raised before the graph runs: no state has changed
                    if "skip_guard_eval_unsafe" not in str(e):
                        raise
                    # the caller changed global state Dynamo guards (threads, autocast, ...): compile and warm again
                    self._warm[kind] = 0
            if flat is None:
                flat = self._first_steps(actions, targets, screen)
                self._warm[kind] = self._warm.get(kind, 0) + 1
        if screen and bool(flat.pop("_invalid")):  # (the compiled step, or the eager one after a failed compile)
            world, self._assigned, state = before
            for live, saved in ((self.world.__dict__, world), (self.state, state)):
                live.clear()
                live.update(saved)
            inputs.raise_invalid(self.groups, actions, targets, self.world.L)
        # what the compiled step leaves out (`_outputs`); a copy each step, since a caller may write into its outputs
        flat.update({k: v.clone() for k, v in self._episode_outputs.items() if k not in flat})
        return self._pack(flat)

    def _first_steps(self, actions: dict, targets: dict, screen: bool) -> dict:
        """A step while a layout's graph may still be compiling: if compiling fails, the eager step (the same function)
        takes over with one warning; a failed compile changed no state, and a genuine error raises again eagerly."""
        try:
            return self._step_fn(actions, targets, screen)
        except Exception as e:  # noqa: BLE001
            if not self._compiled:
                raise
            warnings.warn(f"torch.compile of the env step failed ({type(e).__name__}: {str(e)[:200]}); stepping "
                          "eagerly (trainer.compile_env=false skips the attempt)", stacklevel=3)
            self._compiled, self._step_fn = False, self._core_step
            self.world.search = dataclasses.replace(self.world.search, fused=False)
            return self._step_fn(actions, targets, screen)

    def _fused_step(self, actions: dict[str, torch.Tensor], targets: dict[str, torch.Tensor],
                    screen: bool = False) -> dict:
        """`_core_step` as `torch.compile` traces it (``make_env(..., compile=True)``)."""
        return self._core_step(actions, targets, screen, fused=True)

    def _core_step(self, actions: dict[str, torch.Tensor], targets: dict[str, torch.Tensor],
                   screen: bool = False, fused: bool = False) -> dict:
        """One step's physics, observation, reward; ``screen``: `inputs.screen` inside (output ``_invalid``)."""
        if screen:
            bad, actions, targets = inputs.screen(actions, targets, self.world.L)
        if targets:  # already int64, contiguous, on the env's device (`inputs.check`)
            self._assigned = torch.cat([targets[g.name].T if g.name in targets else
                                        self._assigned[self.group_slice[g.name]]
                                        for g in self.groups if g.mobile], 0)
        self.scenario.extra_commands(self.world, self.state, actions)
        cmd = torch.cat([actions[g.name] for g in self.groups if g.mobile], dim=1).permute(2, 1, 0)  # [3, U, B]
        cmd = cmd * (self.cfg.v_max / (cmd * cmd).sum(0).sqrt().clamp_min(1.0))  # unit ball -> v_max
        self.world.step(cmd)
        out = self._outputs(rewards=True, fused=fused)
        if fused:
            self.world.drop_pair_tables()
        if screen:
            out["_invalid"] = bad
        return out

    def _step_proc_data(self, next_tensordict_out: TensorDictBase) -> TensorDictBase:
        # `_outputs` emits every reward and done entry in its spec shape and dtype (`check_env_specs` tests it)
        return next_tensordict_out

    def _set_seed(self, seed: int | None) -> None:
        self.gen.manual_seed(int(seed) if seed is not None else 0)
