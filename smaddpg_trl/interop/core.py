"""One env of the batched world stepped with NumPy arrays, shared by the PettingZoo and Gymnasium adapters: all
physics, rewards and validation stay in `UAVEnv` (B = 1, ``max_agents = n_agents``), the trainer's world."""

from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict

from ..envs import make_env


class SingleWorld:
    """``scenario`` with ``n_agents`` cooperating UAVs as one env; arrays in, arrays out."""

    def __init__(self, scenario: str, n_agents: int = 6, seed: int | None = None, device: str = "cpu",
                 render_mode: str | None = None, **overrides):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if not (isinstance(n_agents, int) and not isinstance(n_agents, bool) and n_agents >= 1):
            raise ValueError(f"n_agents must be an integer >= 1, got {n_agents!r}")
        self.env = make_env(scenario, num_envs=1, n_agents=n_agents, max_agents=n_agents,
                            seed=0 if seed is None else seed, device=device, **overrides)
        self.scenario, self.n_agents = scenario, n_agents
        self.lead = self.env.scenario.lead  # the cooperating UAVs: ``targets`` and the team reward are theirs
        self.groups, self.n_landmarks, self.max_steps = self.env.groups, self.env.world.L, self.env.cfg.max_steps
        self.info_keys = ("success", *(k.name for k in self.env.scenario.info_keys if k.rate), "collisions")
        self.td: TensorDict | None = None
        self.record, self.frames = render_mode is not None, []  # keep the episode's frames for render_rgb

    def reset(self, seed: int | None = None) -> dict[str, np.ndarray]:
        if seed is not None:
            self.env.set_seed(seed)
        self.td = self.env.reset()
        self._record(self.td)
        return self.observations(self.td)

    def step(self, actions: dict[str, np.ndarray], targets: np.ndarray | None = None):
        """``actions[group]``: [group size, action_dim] in [-1, 1]; ``targets``: a landmark per UAV (optional).
        Returns (observations, rewards, done, info) with per-group arrays."""
        if self.td is None:
            raise RuntimeError("call reset() before step()")
        for g in self.groups:
            a = np.asarray(actions[g.name], dtype=np.float32).reshape(1, g.size, g.action_dim)
            self.td.set((g.name, "action"), torch.from_numpy(a).to(self.env.device))
        if targets is not None:
            t = np.asarray(targets, dtype=np.int64).reshape(1, self.n_agents)
            self.td.set((self.lead, "target"), torch.from_numpy(t).to(self.env.device))
        nxt = self.env.step(self.td).get("next")
        self.td = nxt.exclude(*[(g.name, "action") for g in self.groups], (self.lead, "target"))
        self._record(nxt)
        rewards = {g.name: nxt.get((g.name, "reward"))[0, :, 0].cpu().numpy() for g in self.groups}
        info = {k: float(nxt.get(k)[0, 0]) for k in self.info_keys}
        return self.observations(nxt), rewards, bool(nxt.get("done")[0, 0]), info

    def obs_size(self, group) -> int:
        """A group's flat observation size here: its observation, then its sets flattened (B = 1, no padding)."""
        return group.obs_dim + sum(n * f for _, n, f in group.sets)

    def observations(self, td) -> dict[str, np.ndarray]:
        out = {}
        for g in self.groups:
            parts = [td.get((g.name, "observation"))[0]] + [td.get((g.name, k))[0].flatten(-2) for k, _, _ in g.sets]
            out[g.name] = torch.cat(parts, -1).cpu().numpy().astype(np.float32)
        return out

    def _record(self, td) -> None:
        if self.record:
            from ..render import snapshot

            self.frames = (self.frames if td.get("step_count")[0, 0] > 0 else []) + [snapshot(td, self.env.scenario)]

    def render_rgb(self) -> np.ndarray:
        """The episode so far as a 3D picture (trajectories, landmarks, obstacles), H x W x 3 uint8."""
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        from ..render import draw

        fig = Figure(figsize=(6, 5), dpi=80)  # not pyplot's: the user's backend and figure list stay as they are
        draw(fig.add_subplot(projection="3d"), self.frames, self.env, self.scenario)
        canvas = FigureCanvasAgg(fig)
        canvas.draw()
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()
