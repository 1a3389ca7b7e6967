"""Is a slow compiled step this env's or the machine's? (a profiling tool, not a benchmark of record)

    python experiments/step_drift.py [ENVS] [ROUNDS]

Builds ENVS (default 4) compiled deception envs (N = 6, B = 1024, seeds 0..ENVS-1: each its own buffers, so its own
heap layout) in one process and steps them in alternating blocks of 100 steps (the order flipped every round),
printing each block's ms/step. A cause that belongs to one env (where its buffers lie) shows as one env slower in
every round; a cause that belongs to the machine (this VM's shared cores, cache or memory bandwidth) moves every env
at once, between one round and the next. Measured (README "World speed", session 33): every env ran at 1.85-1.87
ms in the first round and at 2.4-2.8 from the second on, all together.
"""

from __future__ import annotations

import statistics
import sys
import time

import torch

from smaddpg_trl.envs import make_env


def main() -> None:
    n_envs = int(sys.argv[1]) if len(sys.argv) > 1 else 4
    rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 8
    torch.set_num_threads(2)
    envs = []
    for i in range(n_envs):
        env = make_env("deception", num_envs=1024, n_agents=6, max_agents=6, compile=True, seed=i)
        td, act = env.reset(), env.full_action_spec.rand()
        for _ in range(5):
            td = env.step(td.update(act))["next"]
        envs.append([env, td, act])
    times: list[list[float]] = [[] for _ in envs]
    for rnd in range(rounds):
        for i in range(n_envs) if rnd % 2 == 0 else reversed(range(n_envs)):
            env, td, act = envs[i]
            td = env.step(td.update(act))["next"]  # (untimed: the caches the last env left)
            t0 = time.perf_counter()
            for _ in range(100):
                td = env.step(td.update(act))["next"]
            times[i].append((time.perf_counter() - t0) / 100 * 1e3)
            envs[i][1] = td
    print("| env | median ms/step | each round, ms/step |\n|---:|---:|---|")
    for i, t in enumerate(times):
        print(f"| {i} | {statistics.median(t):.2f} | " + " ".join(f"{x:.2f}" for x in t) + " |")


if __name__ == "__main__":
    main()
