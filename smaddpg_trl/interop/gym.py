"""The scenarios as Gymnasium environments, registered when ``smaddpg_trl`` is imported::

    import gymnasium as gym
    import smaddpg_trl  # registers smaddpg_trl/Planning-v0, smaddpg_trl/Deception-v0, smaddpg_trl/Communication-v0
    env = gym.make("smaddpg_trl/Deception-v0", n_agents=6)
    # or, without the import: gym.make("smaddpg_trl:smaddpg_trl/Deception-v0")

One env controls every agent of one world (joint control): observations and actions are dicts of per-group
arrays (``{"agents": [N, obs_dim], ...}``, actions in [-1, 1]; with ``targets=True`` also ``"target"``, a landmark
per UAV). The reward is the cooperators' mean; ``info`` holds every agent's ``rewards`` and the outcome so far.
Episodes are truncated after ``max_steps``. For per-agent control use the PettingZoo adapter."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .core import SingleWorld


class UAVGymEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, scenario: str = "deception", n_agents: int = 6, targets: bool = False,
                 render_mode: str | None = None, **overrides):
        self.world = SingleWorld(scenario, n_agents, render_mode=render_mode, **overrides)
        self.render_mode, self.targets = render_mode, targets
        groups = self.world.groups
        self.observation_space = spaces.Dict(
            {g.name: spaces.Box(-np.inf, np.inf, (g.size, self.world.obs_size(g)), np.float32) for g in groups})
        act = {g.name: spaces.Box(-1.0, 1.0, (g.size, g.action_dim), np.float32) for g in groups}
        if targets:
            act["target"] = spaces.MultiDiscrete([self.world.n_landmarks] * n_agents)
        self.action_space = spaces.Dict(act)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        return self.world.reset(seed), {}

    def step(self, action: dict):
        targets = action.get("target") if self.targets else None
        obs, rewards, done, info = self.world.step({k: v for k, v in action.items() if k != "target"}, targets)
        info["rewards"] = rewards
        return obs, float(rewards[self.world.lead].mean()), False, done, info

    def render(self):
        return None if self.render_mode is None else self.world.render_rgb()
