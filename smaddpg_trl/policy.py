"""A `Policy`: every side's trained networks on an env (the local actors and SMADDPG's global network). The trainer
acts through one; `evaluate` and `render` load one from a run directory (`Policy.load`) without a trainer."""

from __future__ import annotations

import random
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf, open_dict
from tensordict import TensorDictBase

from .algos import ALGOS, Algorithm
from .checkpoint import load_checkpoint
from .cli import UserError
from .config import ConfigError, max_agents, restore_config, schedule_scales
from .envs import make_env
from .loop import run_round


def seed_everything(seed: int) -> None:
    torch.manual_seed(seed)
    random.seed(seed)
    np.random.seed(seed)


def make_run_env(cfg, num_envs: int, capacity: int, compile: bool = False):
    """The run's env at ``capacity`` slots and the schedule's first scale (built alike everywhere: the same draws)."""
    return make_env(cfg.scenario.name, num_envs=num_envs, n_agents=schedule_scales(cfg)[0], max_agents=capacity,
                    device=cfg.device, seed=cfg.seed, compile=compile, **OmegaConf.to_container(cfg.scenario.world))


def build_sides(cfg, env, total_steps: int) -> tuple[dict[str, Algorithm], dict[str, list[str]], dict[str, int]]:
    """Each side's algorithm, its groups, and the step at which it picks its targets."""
    sc, S = cfg.scenario, env.cfg.max_steps
    if sc.assign_step >= S:
        raise ConfigError(f"scenario.assign_step must be in [0, S_max={S}), got {sc.assign_step}")
    specs = {g.name: g for g in env.groups}
    algos, groups_of, assign_step = {}, {}, {}
    for side in ("algo", "adversary_algo"):  # each group says which side learns it (`Group.side`)
        acfg, groups = cfg[side], [g.name for g in env.groups if g.side == side]
        if not groups:
            continue
        if why := ALGOS[acfg.name].supports([specs[g] for g in groups]):
            raise ConfigError(f"{side}={acfg.name} cannot learn the {side} side of {sc.name!r}: {why}")
        algos[side] = ALGOS[acfg.name](acfg, env, groups, env.device, total_steps, imitation=cfg.flight[side])
        groups_of[side] = groups
        step, why = acfg.get("assign_step"), ""
        if step is None:  # the side's group's own default, else the scenario's
            own = [specs[g].assign_step for g in groups if specs[g].personality and specs[g].assign_step is not None
                   and ALGOS[acfg.name].needs_personality]
            step = own[0] if own else sc.assign_step
            why = (f" ({sc.name}'s default for this side: set {side}.assign_step, or a longer "
                   f"scenario.world.max_steps)") if own else ""
        if not 0 <= step < S:
            raise ConfigError(f"{side}.assign_step must be in [0, S_max={S}), got {step}{why}")
        assign_step[side] = step
    learners = {g: lr for a in algos.values() for g, lr in a.learners.items()}
    for a in algos.values():  # MADDPG's critics take every agent's next action, both sides
        a.connect(learners)
    return algos, groups_of, assign_step


class Policy:
    """Every side's networks on ``env``; `act` is Alg. 1 lines 8-10 for one step of all envs."""

    def __init__(self, env, algos: dict[str, Algorithm], assign_step: dict[str, int], cfg=None):
        self.env, self.algos, self.assign_step, self.cfg = env, algos, assign_step, cfg

    @property
    def target_groups(self) -> set[str]:
        """The groups whose targets a side's global network picks."""
        return {a.target_group for a in self.algos.values() if a.target_group}

    def act(self, td: TensorDictBase, t: int, targets: dict | None, explore: bool):
        """Step ``t``: (td, targets {side: [B, n]} picked at the side's assign step, held; sides that picked now)."""
        targets, decided = dict(targets or {}), []
        for name, a in self.algos.items():
            if t == self.assign_step[name] and (chosen := a.choose_targets(td, explore)) is not None:  # line 10: A^seq
                targets[name] = chosen
                decided.append(name)
        for name, tg in targets.items():
            td.set((self.algos[name].target_group, "target"), tg)
        for a in self.algos.values():
            td = a.act(td, explore)  # line 9: A^ddpg from the local actors (+ noise while training)
        return td, targets, decided

    def rollout(self, n_agents: torch.Tensor, explore: bool = False) -> dict:
        """One round of episodes at these scales, nothing learned."""
        return run_round(self.env, self, n_agents, explore=explore)

    @classmethod
    def load(cls, run_dir: Path, num_envs: int, seed: int, n_agents: int = 0, adversary: str = "",
             checkpoint: str = "last", device: str = "cpu",
             world: dict | None = None) -> tuple[Policy, int, str | None]:
        """A run's policies (and optionally another run's adversary) on ``num_envs`` fresh envs: (policy, n_agents
        to run at, adversary description or None). ``n_agents`` beyond the run's slots: each algorithm's
        `load_policy` fills the new slots or refuses. ``world``: overrides of the run's world (same obs sizes)."""
        def read(d: Path) -> dict:
            path = d / "checkpoints" / f"{checkpoint}.pt"
            if not path.exists():
                raise UserError(f"run_dir {str(d)!r} has no checkpoints/{checkpoint}.pt")
            return load_checkpoint(path, device)

        state = read(run_dir)
        cfg = restore_config(state["config"])
        cfg.trainer.num_envs, cfg.trainer.progress, cfg.seed, cfg.device = num_envs, False, seed, device
        if world:
            with open_dict(cfg.scenario.world):
                cfg.scenario.world.update(world)
        M = state["max_agents"]
        if n_agents < 0:
            raise UserError(f"n_agents must be >= 1 (0: the run's largest scale), got {n_agents}")
        n = n_agents or max(schedule_scales(cfg))  # default: the largest scale it trained at
        cfg.scenario.max_agents = max(M, n)
        seed_everything(seed)
        try:
            env = make_run_env(cfg, num_envs, capacity=max_agents(cfg))
        except (ValueError, TypeError) as e:  # make_env names a bad world key or value
            if not world:
                raise
            raise UserError(f"world: {e}") from None
        algos, _, assign_step = build_sides(cfg, env, total_steps=1)
        dims = {g.name: g.obs_dim for g in env.groups}
        if n <= M:
            check_compatible(state, env, algos)
        if n <= M and not state.get("policy_only"):
            for k, a in algos.items():
                a.load_state_dict(state["sides"][k])
        else:  # beyond the trained slots: every observation must be scale-free, new slots start from θ_N
            for g, d in state["obs_dims"].items():
                if (now := dims.get(g)) != d:
                    raise UserError(f"n_agents must be in [1, max_agents={M}] for this run: {cfg.scenario.name}'s "
                                    f"{g} observation grows with max_agents ({d} at {M}, {now} at {n}), got {n_agents}")
            for k, a in algos.items():
                try:
                    a.load_policy(state["sides"][k])
                except ValueError as e:
                    raise UserError(f"n_agents={n} exceeds the run's max_agents={M}: {e}") from None
        adv_from = None
        if adversary:
            if "adversary_algo" not in algos:
                raise UserError(f"adversary= needs a scenario with an adversary; {cfg.scenario.name!r} has none")
            other = read(Path(adversary))
            ocfg = restore_config(other["config"])
            opp = [g.name for g in env.groups if g.side == "adversary_algo"]
            same_obs = all(other["obs_dims"].get(g) == state["obs_dims"][g] for g in opp)
            if ocfg.scenario.name != cfg.scenario.name or not same_obs:
                raise UserError(f"adversary run {adversary!r} is not compatible (scenario {ocfg.scenario.name!r}, "
                                f"adversary observation {[other['obs_dims'].get(g) for g in opp]})")
            if dict(ocfg.adversary_algo) != dict(cfg.adversary_algo):  # Table 3's cross-play: another algorithm
                mixed = cfg.copy()
                mixed.adversary_algo = ocfg.adversary_algo
                other_algos, _, other_step = build_sides(mixed, env, total_steps=1)
                algos["adversary_algo"] = other_algos["adversary_algo"]
                assign_step["adversary_algo"] = other_step["adversary_algo"]
            adv = algos["adversary_algo"]
            (adv.load_policy if other.get("policy_only") else adv.load_state_dict)(other["sides"]["adversary_algo"])
            adv_from = f"{ocfg.adversary_algo.name} ({adversary})"
        return cls(env, algos, assign_step, cfg), n, adv_from


def check_compatible(state: dict, env, algos: dict[str, Algorithm]) -> None:
    """A checkpoint loads only into the observation sizes, agent slots and algorithms it was trained with."""
    dims, M = {g.name: g.obs_dim for g in env.groups}, env.M
    if state.get("obs_dims") != dims or state.get("max_agents") != M:
        raise ConfigError(f"checkpoint is from an incompatible configuration: observation sizes "
                          f"{state.get('obs_dims')} / max_agents {state.get('max_agents')}, this run has {dims} / {M}")
    for k, a in algos.items():
        if k not in state["sides"]:
            raise ConfigError(f"checkpoint has no {k} (it holds {sorted(state['sides'])})")
        if (stored := state["sides"][k].get("name")) != a.name:
            raise ConfigError(f"checkpoint is from an incompatible configuration: it was trained with "
                              f"{k}={stored}, this run has {k}={a.name}")
