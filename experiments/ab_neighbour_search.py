"""Issue 12: the eager step with `neighbour_search=all_pairs` against `blocks` (`envs.spatial.knn`), deception, both
envs built and stepped in one process, alternated three times from the same reset, 1 thread; medians of 3 x 2 steps.

    python experiments/ab_neighbour_search.py B N
"""

import statistics
import sys
import time

import torch

from smaddpg_trl.envs import make_env

torch.set_num_threads(1)
B, N = int(sys.argv[1]), int(sys.argv[2])
envs = {m: make_env("deception", num_envs=B, n_agents=N, max_agents=N, compile=False, seed=0, neighbour_search=m)
        for m in ("all_pairs", "blocks")}
tds = {m: e.reset() for m, e in envs.items()}
act = envs["blocks"].full_action_spec.rand()
for m in envs:
    tds[m] = envs[m].step(tds[m].update(act))["next"]
res: dict = {m: [] for m in envs}
for _ in range(3):
    for m, e in envs.items():
        t = time.perf_counter()
        for _ in range(2):
            tds[m] = e.step(tds[m].update(act))["next"]
        res[m].append((time.perf_counter() - t) / 2 * 1e3)
for m, v in res.items():
    print(f"B={B} N={N} {m}: ms/step {statistics.median(v):.0f} ({', '.join(f'{x:.0f}' for x in v)})")
