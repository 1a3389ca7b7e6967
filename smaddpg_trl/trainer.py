"""The trainer: a run's rounds of Alg. 1 (`loop.run_round`) with the replay buffers, RNG state, checkpoints and
the run log around them; the trained networks are a `Policy` (`evaluate` and `render` load one without it)."""

from __future__ import annotations

import logging
import math
import random
import time
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf
from tensordict import TensorDictBase
from torchrl.data import TensorDictReplayBuffer

from .algos import Algorithm
from .buffers.storage import GatherStorage, StoredPrioritySampler
from .checkpoint import load_checkpoint, write_checkpoint
from .config import ConfigError, env_compiles, max_agents
from .flight import NEAR_MISS, Label, TeacherKind
from .loop import run_round
from .metrics import SECTIONS, csv_columns
from .modules.local import expand_done
from .policy import Policy, build_sides, check_compatible, make_run_env, seed_everything
from .runlog import RunLog
from .schedule import Schedule

logging.getLogger("torchrl").setLevel(logging.WARNING)  # no per-buffer INFO lines under the progress bar


class TrainingDiverged(RuntimeError):
    """A loss or a parameter became NaN/Inf: the run stops, its last good checkpoint is kept."""


class Side:
    """One side's algorithm and its replay buffer."""

    def __init__(self, algo: Algorithm, groups: list[str], buffer_size: int, batch_size: int, device,
                 near_miss: float = 1.0):
        self.algo, self.groups, self.near_miss = algo, groups, near_miss  # `FlightConfig.near_miss_priority`
        self.keys = list(dict.fromkeys(algo.keys()))
        self.rb = TensorDictReplayBuffer(storage=GatherStorage(buffer_size, device=device), batch_size=batch_size,
                                         sampler=StoredPrioritySampler(NEAR_MISS) if near_miss > 1 else None)

    def store(self, td: TensorDictBase, cost: float = 0.0) -> None:
        """Store a transition (``td`` untouched), ``cost`` x the filter's intervention off the cooperators' reward."""
        data = td.select(*self.keys, ("next", "done"), ("next", "terminated"))
        if cost:
            key = ("next", "agents", self.algo.reward_key("agents"))
            data.set(key, data.get(key) - cost * td.get(("agents", "intervention")))
        if self.near_miss > 1:  # some UAV in contact or inside a critical zone after this step
            hit = (td.get(("next", "collisions")) + td.get(("next", "pseudo_collisions"))).squeeze(-1) > 0
            data.set(NEAR_MISS, 1.0 + (self.near_miss - 1.0) * hit.float())
        for g in self.groups:
            expand_done(data, g)
        # contiguous rows: the env emits batch-last views, and the lazy storage keeps the layout of its first batch
        self.rb.extend(data.exclude(("next", "done"), ("next", "terminated")).contiguous())

    def buffer_state(self) -> dict:
        """The filled part and the write cursor (`ReplayBuffer.state_dict` saves the whole preallocated capacity)."""
        rb, n = self.rb, len(self.rb)
        data = rb.storage[:n] if n else None  # below capacity, a view into the whole preallocated storage: copied
        return {"data": data.clone() if 0 < n < rb.storage.max_size else data, "writer": rb.writer.state_dict()}

    def load_buffer_state(self, state: dict) -> None:
        """Refill in storage order (the same layout the buffer had), then restore the writer's cursor."""
        if state["data"] is not None:
            self.rb.extend(state["data"])
        self.rb.writer.load_state_dict(state["writer"])


class Trainer:
    def __init__(self, cfg, run_dir: Path):
        self.cfg, self.run_dir = cfg, Path(run_dir)
        tr, sc, fl = cfg.trainer, cfg.scenario, cfg.flight
        if tr.threads:
            torch.set_num_threads(tr.threads)
        seed_everything(cfg.seed)
        self.schedule = Schedule(cfg.schedule.phases, cfg.schedule.cycle, default=sc.n_agents)
        self.M, self.B = max_agents(cfg), tr.num_envs
        self.env = make_run_env(cfg, self.B, capacity=self.M, compile=env_compiles(cfg))
        self.device, self.S = self.env.device, self.env.cfg.max_steps
        algos, groups_of, assign_step = build_sides(cfg, self.env, total_steps=math.ceil(tr.episodes / self.B) * self.S)
        self.sides: dict[str, Side] = {
            side: Side(a, groups_of[side], cfg[side].buffer_size, cfg[side].batch_size, self.device,
                       near_miss=fl.near_miss_priority if "agents" in a.learners or a.taught() else 1.0)
            for side, a in algos.items()}
        self.policy = Policy(self.env, algos, assign_step, cfg)
        groups = {s.algo.start_group for s in self.sides.values()} - {1}
        if len(groups) > 1:
            raise ConfigError(f"algo.start_group and adversary_algo.start_group must agree (the sides share the "
                              f"round's rollout groups), got {sorted(groups)}")
        self.start_group = groups.pop() if groups else 1
        self.teacher = None  # the flight extension: the RVO filter labels commands (and flies some start groups)
        if fl.teacher == TeacherKind.rvo:
            from .scripted import Teacher

            K = self.start_group
            teach = (torch.arange(self.B, device=self.device) // K) < round(fl.teacher_envs * (self.B // K))
            label = Label(fl.teacher_label).value if fl.algo.teacher_weight > 0 else None  # nothing imitates: no label
            self.teacher = Teacher(self.policy, teach, label=label, cost=fl.intervention_cost,
                                   margin=fl.teacher_margin, horizon=fl.teacher_horizon)
        self.main = self.sides["algo"].algo
        self.updates_per_step = tr.updates_per_step
        self.episode = self.frames = self.updates = 0
        self.best, self.wall = -math.inf, 0.0
        self.logger_id: str | None = None  # the W&B run this run logs to (kept across resumes)

    def run_round(self, explore: bool = True, learn: bool = True) -> dict:
        """B episodes in parallel; with ``learn``, local updates every step and global ones at the end."""
        n_agents = self.schedule.n_agents(self.episode + torch.arange(self.B))
        policy = self.teacher if learn and self.teacher is not None else self.policy
        return run_round(self.env, policy, n_agents, explore=explore, learner=self if learn else None)

    def store(self, td: TensorDictBase) -> None:
        """Alg. 1 line 14, every side's buffer (and its exploration noise's annealing step)."""
        for s in self.sides.values():
            s.store(td, cost=self.cfg.flight.intervention_cost if "agents" in s.algo.learners else 0.0)
            s.algo.step_exploration()

    def warm(self) -> bool:
        return len(self.sides["algo"].rb) >= self.cfg.trainer.warmup_frames

    def update(self) -> dict[str, torch.Tensor]:
        """Alg. 1 lines 16-25: one local update of every side, each from its own buffer."""
        return {k: v for s in self.sides.values() for k, v in s.algo.update(s.rb.sample()).items()}  # keys name groups

    def state_dict(self) -> dict:
        """Everything but the replay buffers (they have their own file)."""
        return {"config": OmegaConf.to_container(self.cfg, resolve=True, enum_to_str=True), "episode": self.episode,
                "frames": self.frames, "updates": self.updates, "best": self.best, "wall": self.wall,
                "sides": {k: s.algo.state_dict() for k, s in self.sides.items()}, "logger_id": self.logger_id,
                "rng": {"torch": torch.get_rng_state(), "env": self.env.gen.get_state(), "random": random.getstate(),
                        "numpy": np.random.get_state()},
                "obs_dims": {g.name: g.obs_dim for g in self.env.groups}, "max_agents": self.M}

    def load_state_dict(self, state: dict) -> None:
        check_compatible(state, self.env, self.policy.algos)
        for k, s in self.sides.items():
            s.algo.load_state_dict(state["sides"][k])
        self.episode, self.frames, self.updates = state["episode"], state["frames"], state["updates"]
        self.best, self.wall, self.logger_id = state["best"], state["wall"], state.get("logger_id")
        rng = state["rng"]
        torch.set_rng_state(rng["torch"])
        self.env.gen.set_state(rng["env"])
        random.setstate(rng["random"])
        np.random.set_state(rng["numpy"])

    def load_replay(self, ckpt: Path, state: dict) -> bool:
        """Refill the replay buffers from the file ``last.pt`` names; False if there is none."""
        name = state.get("replay")
        if not name or not (ckpt.parent / name).exists():
            return False
        buffers = load_checkpoint(ckpt.parent / name, self.device)
        for k, s in self.sides.items():
            s.load_buffer_state(buffers[k])
        return True

    def checkpoint(self, name: str = "last.pt", replay: bool = False) -> Path:
        """``checkpoints/<name>``, with the replay buffers in their own file if ``replay``."""
        buffers = {k: s.buffer_state() for k, s in self.sides.items()} if replay else None
        return write_checkpoint(self.run_dir / "checkpoints", name, self.state_dict(), buffers, self.episode)

    def check_finite(self, row: dict, where: str) -> None:
        """Stop on a NaN/Inf loss or parameter, before anything of this round is checkpointed."""
        bad = [k for s in self.sides.values() for k in s.algo.loss_keys() if not math.isfinite(row.get(k, 0.0))]
        bad += [f"{k} parameters" for k, s in self.sides.items() if not bool(s.algo.finite())]
        if bad:
            last = self.run_dir / "checkpoints" / "last.pt"
            kept = (f"the last good checkpoint {last} is kept" if last.exists() else "no checkpoint was written yet")
            raise TrainingDiverged(f"non-finite values {where} ({', '.join(bad)}): training "
                                   f"stopped; {kept}. Lower algo.lr or algo.reward_scale, or set algo.max_grad_norm")

    def train(self, logger=None) -> dict:
        tr = self.cfg.trainer
        log = RunLog(self.run_dir, self.columns(), tr.episodes, self.episode, logger, self.env.scenario.info_keys,
                     desc=f"{self.cfg.scenario.name}/{self.cfg.algo.name}", progress=tr.progress)
        every, row = tr.checkpoint_every, {}
        while self.episode < tr.episodes:
            t0 = time.perf_counter()
            try:
                r = self.run_round()
            except ValueError:  # the env refuses NaN actions: diverged parameters reach it mid-round
                self.check_finite({}, f"in episodes {self.episode + 1}-{self.episode + self.B}")
                raise
            dt = time.perf_counter() - t0
            self.wall += dt
            self.episode += self.B
            self.frames += self.B * self.S
            self.updates += r["updates"]
            row = log.record(r, episode=self.episode, frames=self.frames, updates=self.updates,
                             fps=self.B * self.S / dt, wall_s=self.wall)
            self.check_finite(row, f"at episode {self.episode}")
            log.progress(self.B, row)
            if row["success"] > self.best:
                self.best = row["success"]
                self.checkpoint("best.pt")
            if (self.episode - self.B) // every < self.episode // every and self.episode < tr.episodes:
                self.checkpoint("last.pt", replay=tr.checkpoint_buffer)  # (the final one is written below)
        log.bar.close()
        self.checkpoint("last.pt", replay=tr.checkpoint_buffer)
        c = self.cfg
        vs = f" vs {c.adversary_algo.name} adversary" if "adversary_algo" in self.sides else ""
        log.curves(f"{c.scenario.name} — {c.algo.name}{vs}", self.schedule.switches(0, self.episode), step=self.episode)
        return row

    def columns(self) -> list[str]:
        cols = csv_columns(self.env.scenario.info_keys)
        for s in self.sides.values():
            cols += s.algo.loss_keys() + s.algo.diag_keys()
        return cols + ["updates", "fps", "wall_s"] + [f"time_{k}" for k in SECTIONS]
