"""The training loop: batched rounds of B env-episodes, local updates every env step, the global
network after each round, metrics / checkpoints / curves into the run directory.

Collection is a lean in-process loop rather than TorchRL's `Collector`: every episode has the same
length (S_max steps, truncation only), so a round is B synchronous episodes that start from one
batched reset carrying each env's scale (the schedule is per episode) and the personality action
is set once at ``assign_step`` — a collector would add a per-step policy/transform pass and split
the round at frame counts instead of episode boundaries. `python -m smaddpg_trl.bench train`
measures both.
"""

from __future__ import annotations

import logging
import math
import random
import time
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf
from tensordict import TensorDict, TensorDictBase
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from .algos import ALGOS, Algorithm, RoundInfo
from .checkpoint import load_checkpoint, save_atomic
from .config import ConfigError, max_agents
from .envs import make_env
from .metrics import MetricsWriter, WandbSink, plot_curves
from .modules.local import expand_done
from .schedule import Schedule

logging.getLogger("torchrl").setLevel(logging.WARNING)  # no per-buffer INFO lines under the progress bar

SIDES = {"adversary"}  # groups learned by adversary_algo; every other group is on the algo's side


class TrainingDiverged(RuntimeError):
    """A loss or a parameter became NaN/Inf: the run stops, its last good checkpoint is kept."""


class Side:
    """One side's algorithm and its replay buffer."""

    def __init__(self, algo: Algorithm, groups: list[str], buffer_size: int, batch_size: int, device):
        self.algo, self.groups = algo, groups
        self.keys = list(dict.fromkeys(algo.keys()))
        self.rb = TensorDictReplayBuffer(storage=LazyTensorStorage(buffer_size, device=device), batch_size=batch_size)

    def store(self, td: TensorDictBase) -> None:
        data = td.select(*self.keys, ("next", "done"), ("next", "terminated"))
        for g in self.groups:
            expand_done(data, g)
        self.rb.extend(data.exclude(("next", "done"), ("next", "terminated")))

    def buffer_state(self) -> dict:
        """The filled part of the replay buffer and its write cursor. (`ReplayBuffer.state_dict` would save
        the whole preallocated capacity — ~1 GB at the defaults — however little of it is filled.)"""
        n = len(self.rb)
        full = n == self.rb.storage.max_size
        data = self.rb.storage[:n] if n else None
        return {"data": data if full or data is None else data.clone(), "writer": self.rb.writer.state_dict()}

    def load_buffer_state(self, state: dict) -> None:
        """Refill in storage order (the same layout the buffer had), then restore the writer's cursor."""
        if state["data"] is not None:
            self.rb.extend(state["data"])
        self.rb.writer.load_state_dict(state["writer"])


class Trainer:
    def __init__(self, cfg, run_dir: Path):
        self.cfg, self.run_dir = cfg, Path(run_dir)
        tr, sc = cfg.trainer, cfg.scenario
        if tr.threads:
            torch.set_num_threads(tr.threads)
        self._seed(cfg.seed)
        self.schedule = Schedule(cfg.schedule.phases, cfg.schedule.cycle, default=sc.n_agents)
        self.M = max_agents(cfg)
        self.B = tr.num_envs
        first = int(self.schedule.n_agents(torch.zeros(1, dtype=torch.long))[0])
        # make_env checks the device (a clear error naming the available ones) and owns it
        self.env = make_env(sc.name, num_envs=self.B, n_agents=first, max_agents=self.M, device=cfg.device,
                            seed=cfg.seed, compile=tr.compile_env, **OmegaConf.to_container(sc.world))
        self.device = self.env.device
        self.S = self.env.cfg.max_steps
        if sc.assign_step >= self.S:
            raise ConfigError(f"scenario.assign_step must be in [0, S_max={self.S}), got {sc.assign_step}")
        self.rounds = math.ceil(tr.episodes / self.B)
        total_steps = self.rounds * self.S
        names = [g.name for g in self.env.groups]
        self.sides: dict[str, Side] = {}
        self.assign_step: dict[str, int] = {}
        specs = {g.name: g for g in self.env.groups}
        for side, acfg, groups in (("algo", cfg.algo, [n for n in names if n not in SIDES]),
                                   ("adversary_algo", cfg.adversary_algo, [n for n in names if n in SIDES])):
            if groups:
                why = ALGOS[acfg.name].supports([specs[g] for g in groups])
                if why:  # the algorithm's own declaration of what it can learn
                    raise ConfigError(f"{side}={acfg.name} cannot learn the {side} side of {sc.name!r}: {why}")
                algo = ALGOS[acfg.name](acfg, self.env, groups, self.device, total_steps)
                self.sides[side] = Side(algo, groups, acfg.buffer_size, acfg.batch_size, self.device)
                step = acfg.get("assign_step")
                step = sc.assign_step if step is None else step
                if not 0 <= step < self.S:
                    raise ConfigError(f"{side}.assign_step must be in [0, S_max={self.S}), got {step}")
                self.assign_step[side] = step
        learners = {g: lr for s in self.sides.values() for g, lr in s.algo.learners.items()}
        for s in self.sides.values():  # MADDPG's critics take every agent's next action, both sides
            s.algo.connect(learners)
        groups = {s.algo.start_group for s in self.sides.values()} - {1}
        if len(groups) > 1:
            raise ConfigError(f"algo.start_group and adversary_algo.start_group must agree (the sides share the "
                              f"round's rollout groups), got {sorted(groups)}")
        self.start_group = groups.pop() if groups else 1
        self.main = self.sides["algo"].algo
        self.has_adv = "adv_success" in self.env.full_observation_spec.keys()
        self.episode = self.frames = self.updates = 0
        self.best = -math.inf
        self.wall = 0.0
        self.logger_id: str | None = None  # the W&B run this run logs to (kept across resumes)

    # ------------------------------------------------------------------ rng
    def _seed(self, seed: int) -> None:
        torch.manual_seed(seed)
        random.seed(seed)
        np.random.seed(seed)

    def rng_state(self) -> dict:
        return {"torch": torch.get_rng_state(), "env": self.env.gen.get_state(), "random": random.getstate(),
                "numpy": np.random.get_state()}

    def set_rng_state(self, s: dict) -> None:
        torch.set_rng_state(s["torch"])
        self.env.gen.set_state(s["env"])
        random.setstate(s["random"])
        np.random.set_state(s["numpy"])

    # ------------------------------------------------------------------ one round
    def act(self, td: TensorDictBase, t: int, targets: dict | None, explore: bool):
        """Every side's actions at step ``t``; each side's targets are chosen at its assign step and held.

        Returns (td, targets {side: [B, n]}, the sides that chose their targets at this step)."""
        targets = dict(targets or {})
        decided = []
        for name, s in self.sides.items():
            if t == self.assign_step[name]:
                chosen = s.algo.choose_targets(td, explore)
                if chosen is not None:
                    targets[name] = chosen
                    decided.append(name)
        for name, tg in targets.items():
            td.set((self.sides[name].algo.target_group, "target"), tg)
        for s in self.sides.values():
            td = s.algo.act(td, explore)
        return td, targets, decided

    def run_round(self, explore: bool = True, learn: bool = True, n_agents: torch.Tensor | None = None) -> dict:
        """B episodes in parallel; with ``learn``, local updates every step and global ones at the end."""
        B, S, dev, sides = self.B, self.S, self.device, self.sides
        if n_agents is None:
            n_agents = self.schedule.n_agents(self.episode + torch.arange(B))
        n_agents = n_agents.to(dev)
        td = self.env.reset(TensorDict({"n_agents": n_agents}, batch_size=[B], device=dev))
        K = self.start_group
        if learn and K > 1:  # K rollouts of each start state (the elite ranking compares within a group)
            td = self.env.copy_start((torch.arange(B, device=dev) // K) * K)
            n_agents = td.get(("agents", "mask")).sum(-1)
        start = td
        for s in sides.values():
            s.algo.begin_round(td)
        mask = td.get(("agents", "mask")).float()
        n_active = mask.sum(-1).clamp_min(1.0)
        ret = torch.zeros(B, device=dev)
        collisions = torch.zeros(B, device=dev)
        # per-slot task and flight returns of every side's target group (SMADDPG's per-agent credit)
        tgroups = {s.algo.target_group for s in sides.values() if s.algo.target_group}
        slot_task = {g: torch.zeros(td.get((g, "mask")).shape, device=dev) for g in tgroups}
        slot_flight = {g: torch.zeros_like(v) for g, v in slot_task.items()}
        losses: dict[str, torch.Tensor] = {}
        n_updates = 0
        targets: dict = {}
        decisions: dict[str, TensorDictBase] = {}
        for t in range(S):
            td, targets, decided = self.act(td, t, targets, explore)
            for name in decided:
                decisions[name] = td.clone()  # what the side's global network saw (its elite-memory entry)
            td = self.env.step(td)
            nxt = td.get("next")
            ret += (nxt.get(("agents", "reward")).squeeze(-1) * mask).sum(-1) / n_active
            collisions += nxt.get("collisions").squeeze(-1)
            for g in tgroups:
                slot_task[g] += nxt.get((g, "reward")).squeeze(-1)
                slot_flight[g] += nxt.get((g, "flight_reward")).squeeze(-1)
            if learn:
                for s in sides.values():
                    s.store(td)
                    s.algo.step_exploration()
                if len(self.sides["algo"].rb) >= self.cfg.trainer.warmup_frames:
                    for _ in range(self.cfg.trainer.updates_per_step):
                        for s in sides.values():
                            for k, v in s.algo.update(s.rb.sample()).items():
                                losses[k] = losses[k] + v if k in losses else v
                        n_updates += 1
            td = nxt
        arrived = (td.get(("agents", "arrived")).float() * mask).sum(-1) / n_active  # at their own targets
        out = {"n_agents": n_agents.float(), "reward": ret, "success": td.get("success").squeeze(-1),
               "arrived": arrived,
               "collisions": collisions, "updates": n_updates,
               "losses": {k: v / max(n_updates, 1) for k, v in losses.items()}}
        for k in ("adv_success", "goal_dist", "adv_goal_dist"):  # final values (distances in metres)
            if k in td.keys():
                out[k] = td.get(k).squeeze(-1)
        out["start"], out["decisions"] = start, decisions  # the layouts and what each side decided (evaluate)
        if learn:
            for name, s in sides.items():
                g = s.algo.target_group
                if g is None:
                    continue
                gm = td.get((g, "mask")).float()
                info = RoundInfo(decision=decisions.get(name), targets=targets.get(name),
                                 returns=(slot_task[g] * gm).sum(-1) / gm.sum(-1).clamp_min(1.0), n_agents=n_agents,
                                 slot_task=slot_task[g], slot_flight=slot_flight[g])
                out["losses"].update(s.algo.end_round(info))
        return out

    # ------------------------------------------------------------------ checkpoints
    def state_dict(self) -> dict:
        """Everything but the replay buffers (those go to their own file, see `checkpoint`)."""
        return {"config": OmegaConf.to_container(self.cfg, resolve=True), "episode": self.episode,
                "frames": self.frames, "updates": self.updates, "best": self.best, "wall": self.wall,
                "sides": {k: s.algo.state_dict() for k, s in self.sides.items()}, "rng": self.rng_state(),
                "obs_dims": self.obs_dims(), "max_agents": self.M, "logger_id": self.logger_id}

    def obs_dims(self) -> dict[str, int]:
        """Observation size per group: what a checkpoint must match to be loaded."""
        return {g.name: g.obs_dim for g in self.env.groups}

    def load_state_dict(self, state: dict, *, training: bool = True) -> None:
        dims = self.obs_dims()
        if state.get("obs_dims") != dims or state.get("max_agents") != self.M:
            raise ConfigError(f"checkpoint is from an incompatible configuration: observation sizes "
                              f"{state.get('obs_dims')} / max_agents {state.get('max_agents')}, this run has {dims} / "
                              f"{self.M}")
        for k, s in self.sides.items():
            if k not in state["sides"]:
                raise ConfigError(f"checkpoint has no {k} (it holds {sorted(state['sides'])})")
            stored = state["sides"][k].get("name")
            if stored != s.algo.name:
                raise ConfigError(f"checkpoint is from an incompatible configuration: it was trained with "
                                  f"{k}={stored}, this run has {k}={s.algo.name}")
        for k, s in self.sides.items():
            s.algo.load_state_dict(state["sides"][k])
        if training:
            self.episode, self.frames, self.updates = state["episode"], state["frames"], state["updates"]
            self.best, self.wall = state["best"], state["wall"]
            self.logger_id = state.get("logger_id")
            self.set_rng_state(state["rng"])

    def load_replay(self, ckpt: Path, state: dict) -> bool:
        """Refill the replay buffers from the file ``last.pt`` names; False (buffers left empty) if there is none."""
        name = state.get("replay")
        path = ckpt.parent / name if name else None
        if path is None or not path.exists():
            return False
        buffers = load_checkpoint(path, self.device)
        for k, s in self.sides.items():
            s.load_buffer_state(buffers[k])
        return True

    def checkpoint(self, name: str = "last.pt", replay: bool = False) -> Path:
        """Write ``checkpoints/<name>`` atomically. With ``replay`` the replay buffers go first to their own
        ``replay-<episode>.pt`` (atomic too), which the checkpoint then names; older buffer files are removed
        only after that, so a crash at any moment leaves a ``last.pt`` whose buffer file exists."""
        ckpt_dir = self.run_dir / "checkpoints"
        path = ckpt_dir / name
        state = self.state_dict()
        if replay:
            state["replay"] = f"replay-{self.episode}.pt"
            save_atomic({k: s.buffer_state() for k, s in self.sides.items()}, ckpt_dir / state["replay"])
        save_atomic(state, path)
        if name == "last.pt":  # buffer files last.pt does not name (older ones, orphans of a crash) go, and so
            for old in ckpt_dir.glob("replay-*.pt"):  # do half-written temp files of a killed process
                if old.name != state.get("replay"):
                    old.unlink(missing_ok=True)
            for tmp in ckpt_dir.glob("*.pt.tmp*"):
                tmp.unlink(missing_ok=True)
        return path

    def check_finite(self, row: dict, where: str = "") -> None:
        """Stop on a NaN/Inf loss or parameter, before anything of this round is checkpointed."""
        bad = [k for s in self.sides.values() for k in s.algo.loss_keys() if not math.isfinite(row.get(k, 0.0))]
        bad += [f"{k} parameters" for k, s in self.sides.items() if not bool(s.algo.finite())]
        if bad:
            last = self.run_dir / "checkpoints" / "last.pt"
            kept = (f"the last good checkpoint {last} is kept" if last.exists() else "no checkpoint was written yet")
            where = where or f"at episode {self.episode}"
            raise TrainingDiverged(f"non-finite values {where} ({', '.join(bad)}): training "
                                   f"stopped; {kept}. Lower algo.lr or algo.reward_scale, or set algo.max_grad_norm")

    # ------------------------------------------------------------------ the run
    def train(self, logger=None) -> dict:
        from tqdm import tqdm

        tr = self.cfg.trainer
        writer = MetricsWriter(self.run_dir / "metrics.csv", self.columns())
        writer.truncate_after(self.episode)
        bar = tqdm(total=tr.episodes, initial=min(self.episode, tr.episodes), unit="ep",
                   disable=None if tr.progress else True,  # None: no bar when stderr is not a terminal (logs)
                   dynamic_ncols=True, desc=f"{self.cfg.scenario.name}/{self.cfg.algo.name}")
        next_ckpt = (self.episode // tr.checkpoint_every + 1) * tr.checkpoint_every
        row = {}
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
            row = {"episode": self.episode, "frames": self.frames, "n_agents": r["n_agents"].mean().item(),
                   "reward": r["reward"].mean().item(), "success": r["success"].mean().item()}
            if self.has_adv:
                row["adv_success"] = r["adv_success"].mean().item()
            row["arrived"] = r["arrived"].mean().item()
            for k in ("goal_dist", "adv_goal_dist"):
                if k in r:
                    row[k] = r[k].mean().item()
            row["collisions"] = r["collisions"].mean().item()
            row.update({k: v.item() for k, v in r["losses"].items()})
            row.update(updates=self.updates, fps=self.B * self.S / dt, wall_s=self.wall)
            writer.write(row)
            if logger is not None:
                logger.log(row, step=self.episode)
            self.check_finite(row)
            bar.update(min(self.B, tr.episodes - bar.n))
            post = {"N": f"{row['n_agents']:.0f}", "succ": f"{row['success']:.2f}"}
            if self.has_adv:
                post["adv"] = f"{row['adv_success']:.2f}"
            bar.set_postfix(post, refresh=False)
            if row["success"] > self.best:
                self.best = row["success"]
                self.checkpoint("best.pt")
            if self.episode >= next_ckpt and self.episode < tr.episodes:  # the final one is written below
                self.checkpoint("last.pt", replay=tr.checkpoint_buffer)
                next_ckpt = (self.episode // tr.checkpoint_every + 1) * tr.checkpoint_every
        bar.close()
        self.checkpoint("last.pt", replay=tr.checkpoint_buffer)
        curves = self.plot()
        if logger is not None and curves is not None:
            logger.log_figure(curves, step=self.episode)
        return row

    def columns(self) -> list[str]:
        cols = ["episode", "frames", "n_agents", "reward", "success"] + (["adv_success"] if self.has_adv else [])
        cols += ["arrived", "goal_dist"] + (["adv_goal_dist"] if self.has_adv else []) + ["collisions"]
        for s in self.sides.values():
            cols += s.algo.loss_keys() + s.algo.diag_keys()
        return cols + ["updates", "fps", "wall_s"]

    def plot(self) -> Path | None:
        c = self.cfg
        title = f"{c.scenario.name} — {c.algo.name}" + (f" vs {c.adversary_algo.name} adversary"
                                                       if "adversary_algo" in self.sides else "")
        return plot_curves(self.run_dir / "metrics.csv", self.run_dir / "curves.png", title=title,
                           phases=self.schedule.switches(0, self.episode))


def make_logger(cfg, run_dir: Path, run_id: str | None = None):
    """The W&B sink for ``logger=wandb`` (``run_id``: continue that W&B run), None for ``csv``."""
    if cfg.logger.name == "wandb":
        name = f"{cfg.scenario.name}-{cfg.algo.name}-s{cfg.seed}"
        return WandbSink(cfg.logger, run_dir, name, OmegaConf.to_container(cfg, resolve=True), run_id=run_id)
    if cfg.logger.name != "csv":
        raise ConfigError(f"logger.name must be 'csv' or 'wandb', got {cfg.logger.name!r}")
    return None
