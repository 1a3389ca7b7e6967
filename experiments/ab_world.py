"""A/B of `World` against an earlier commit's, in one process, alternated.

    python experiments/ab_world.py c88000c [steps] [B:N,B:N,...]

The earlier commit's `envs/world.py` (`git show <commit>:smaddpg_trl/envs/world.py`) supplies every method of its
`World`, swapped into the current class for the "old" timings; everything else (scenarios, env) is the current code.
Deception, random actions, `EnvBase.step` + `step_mdp`, 1 thread; medians of ``steps`` steps, then of 3
alternations.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
import types

import torch
from tensordict import TensorDict
from torchrl.envs.utils import step_mdp

import smaddpg_trl.envs.world as W
from smaddpg_trl.envs import make_env


def old_world(commit: str) -> types.ModuleType:
    src = subprocess.run(["git", "show", f"{commit}:smaddpg_trl/envs/world.py"], capture_output=True, text=True,
                         check=True).stdout
    mod = types.ModuleType("world_old")
    src = src.replace("from .config", "from smaddpg_trl.envs.config").replace("from .kinematics",
                                                                             "from smaddpg_trl.envs.kinematics")
    exec(compile(src, "world_old", "exec"), mod.__dict__)  # our own repository's file at that commit
    return mod


def step_ms(B: int, N: int, steps: int) -> float:
    env = make_env("deception", num_envs=B, n_agents=N, max_agents=N, seed=0)
    td = env.reset(TensorDict({"n_agents": torch.full((B,), N)}, batch_size=[B]))
    for _ in range(3):
        td = step_mdp(env.step(td.update(env.full_action_spec.rand())))
    ts = []
    for _ in range(steps):
        t = time.perf_counter()
        td = step_mdp(env.step(td.update(env.full_action_spec.rand())))
        ts.append(time.perf_counter() - t)
    return 1e3 * statistics.median(ts)


def main() -> None:
    commit, steps = sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 20
    configs = [tuple(int(x) for x in c.split(":")) for c in sys.argv[3].split(",")] if len(sys.argv) > 3 else [
        (64, 6), (1024, 6), (1024, 24), (64, 48)]
    torch.set_num_threads(1)
    old = old_world(commit)
    def methods(cls) -> dict:
        return {k: v for k, v in vars(cls).items() if isinstance(v, (types.FunctionType, property))}

    impls = {"old": methods(old.World), "new": methods(W.World)}
    print(f"| deception: B | N | {commit}: ms/step | now: ms/step | speed-up |\n|---:|---:|---:|---:|---:|")
    for B, N in configs:
        r = {k: [] for k in impls}
        for _ in range(3):
            for k, impl in impls.items():
                for name, fn in impl.items():
                    setattr(W.World, name, fn)
                r[k].append(step_ms(B, N, steps))
        o, n = statistics.median(r["old"]), statistics.median(r["new"])
        print(f"| {B} | {N} | {o:.2f} | {n:.2f} | {o / n:.2f}x |", flush=True)


if __name__ == "__main__":
    main()
