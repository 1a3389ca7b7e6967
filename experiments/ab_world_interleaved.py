"""The world's step + its three neighbour selections, an earlier commit's `World` against today's, interleaved call by
call in one process (finer than `ab_world.py`'s blocks of steps, which this VM's drift swamps at small sizes); also
checks both give the same numbers bit for bit.

    python experiments/ab_world_interleaved.py B N [commit]
"""
import os
import statistics
import sys
import time

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from ab_world import old_world

from smaddpg_trl.envs import make_env

torch.set_num_threads(1)
old = old_world(sys.argv[3] if len(sys.argv) > 3 else "77da17a")
B, N = int(sys.argv[1]), int(sys.argv[2])
env = make_env("deception", num_envs=B, n_agents=N, max_agents=N, seed=0)
td = env.reset()
for _ in range(5):
    td = env.step(td.update(env.full_action_spec.rand()))["next"]
wn = env.world
wo = old.World.__new__(old.World)
wo.__dict__.update({k: (v.clone() if torch.is_tensor(v) else v) for k, v in wn.__dict__.items()})
cmd = torch.rand(3, wn.U, B) * 5
def feats(w):
    w.step(cmd)
    return w.nearest(w.uav, 3, True), w.nearest(w.obstacles, 4, True), w.nearest(w.landmarks, 4, False)
res = {"old": [], "new": []}
for i in range(400):
    for name, w in (("old", wo), ("new", wn)) if i % 2 else (("new", wn), ("old", wo)):
        t = time.perf_counter()
        feats(w)
        res[name].append(time.perf_counter() - t)
a, b = feats(wo), feats(wn)
print("same:", all(torch.equal(x, y) for x, y in zip(a, b)), torch.equal(wo.dist, wn.dist), torch.equal(wo.p, wn.p))
o, n = statistics.median(res["old"]) * 1e3, statistics.median(res["new"]) * 1e3
print(f"B={B} N={N}: world step + 3 nearest: old {o:.3f} ms, new {n:.3f} ms, {o/n:.2f}x")
