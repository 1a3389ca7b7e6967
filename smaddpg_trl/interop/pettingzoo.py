"""The 3D world as a PettingZoo `ParallelEnv` (``pip install -e ".[pettingzoo]"``)::

    from smaddpg_trl.interop.pettingzoo import parallel_env
    env = parallel_env("deception", n_agents=6)
    obs, infos = env.reset(seed=0)
    while env.agents:
        obs, rewards, terminations, truncations, infos = env.step({a: env.action_space(a).sample() for a in env.agents})

Agents are ``uav_0 … uav_{N-1}`` plus ``adversary_0`` or ``speaker_0``, acting in [-1, 1]. With ``targets=True``
a UAV's action is ``{"action": Box, "target": Discrete(n_landmarks)}`` (the landmark it flies to; else its
nearest). Episodes end by truncation after ``max_steps``; ``infos`` then carry ``success`` and the rates."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from .core import SingleWorld


class UAVParallelEnv(ParallelEnv):
    metadata = {"name": "smaddpg_trl_uav_v0", "render_modes": ["rgb_array"], "is_parallelizable": True}

    def __init__(self, scenario: str = "deception", n_agents: int = 6, targets: bool = False,
                 render_mode: str | None = None, seed: int | None = None, **overrides):
        self.world = SingleWorld(scenario, n_agents, seed=seed, render_mode=render_mode, **overrides)
        self.render_mode, self.targets = render_mode, targets
        self.metadata = {**self.metadata, "name": f"smaddpg_trl_{scenario}_v0"}
        self._slot: dict[str, tuple[str, int]] = {}  # agent name -> (group, index in the group)
        self._obs_spaces, self._act_spaces = {}, {}  # one space object per agent (PettingZoo seeds each)
        for g in self.world.groups:
            lead = g.name == self.world.lead
            for i in range(g.size):
                a = f"{'uav' if lead else g.name}_{i}"
                self._slot[a] = (g.name, i)
                self._obs_spaces[a] = spaces.Box(-np.inf, np.inf, (self.world.obs_size(g),), np.float32)
                box = spaces.Box(-1.0, 1.0, (g.action_dim,), np.float32)
                self._act_spaces[a] = (spaces.Dict({"action": box, "target": spaces.Discrete(self.world.n_landmarks)})
                                       if targets and lead else box)
        self.possible_agents = list(self._slot)
        self.agents: list[str] = []

    def observation_space(self, agent: str) -> spaces.Box:
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        return self._act_spaces[agent]

    def _split(self, per_group: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        return {a: per_group[g][i] for a, (g, i) in self._slot.items()}

    def reset(self, seed: int | None = None, options: dict | None = None):
        obs = self.world.reset(seed)
        self.agents = list(self.possible_agents)
        return self._split(obs), {a: {} for a in self.agents}

    def step(self, actions: dict):
        if not self.agents:
            raise RuntimeError("the episode has ended: call reset()")
        per_group = {g.name: np.zeros((g.size, g.action_dim), np.float32) for g in self.world.groups}
        # with targets=True a UAV that sends no action this step keeps the landmark it flies to
        targets = self.world.td.get((self.world.lead, "assigned"))[0].cpu().numpy().copy() if self.targets else None
        for a, act in actions.items():
            if a not in self._slot:
                raise ValueError(f"unknown agent {a!r}; agents are {self.possible_agents}")
            g, i = self._slot[a]
            if isinstance(act, dict):
                act, targets[i] = act["action"], act["target"]
            per_group[g][i] = act
        obs, rewards, done, info = self.world.step(per_group, targets)
        names = list(self.agents)  # every agent acts until the episode ends
        infos = {a: (dict(info) if done else {}) for a in names}
        if done:
            self.agents = []
        rewards = {a: float(r) for a, r in self._split(rewards).items()}
        return self._split(obs), rewards, dict.fromkeys(names, False), dict.fromkeys(names, done), infos

    def state(self) -> np.ndarray:
        """Every agent's observation, concatenated (a centralised critic's input)."""
        return np.concatenate([o.reshape(-1) for o in self.world.observations(self.world.td).values()])

    def render(self):
        return None if self.render_mode is None else self.world.render_rgb()


def parallel_env(scenario: str = "deception", **kwargs) -> UAVParallelEnv:
    return UAVParallelEnv(scenario, **kwargs)
