"""The compiled N = 6, B = 1024 step against the heap's layout (a profiling tool, not a benchmark of record).

    python experiments/heap_layout.py [PAD_FLOATS] [BLOCKS]

One compiled deception env (N = 6, B = 1024); blocks of 5 x 100 steps, and between blocks one tensor of PAD_FLOATS x
(block + 1) floats allocated and kept (default 1000), which moves where glibc places the next steps' buffers. Prints
each block's median ms/step and its minor page faults a step. Measured (README "World speed", session 33): the step
sits at ~1.8 or ~2.5 ms with 0-1 faults a step in both states; a run is fast throughout, slow throughout, or switches
at one allocation and stays; 4,200 steps without allocations stay where they started.
"""

from __future__ import annotations

import resource
import statistics
import sys
import time

import torch

from smaddpg_trl.envs import make_env


def main() -> None:
    pad = int(sys.argv[1]) if len(sys.argv) > 1 else 1000
    blocks = int(sys.argv[2]) if len(sys.argv) > 2 else 10
    torch.set_num_threads(2)
    env = make_env("deception", num_envs=1024, n_agents=6, max_agents=6, compile=True, seed=0)
    td, act = env.reset(), env.full_action_spec.rand()
    for _ in range(5):
        td = env.step(td.update(act))["next"]
    kept = []
    for i in range(blocks):
        f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        ts = []
        for _ in range(5):
            t0 = time.perf_counter()
            for _ in range(100):
                td = env.step(td.update(act))["next"]
            ts.append((time.perf_counter() - t0) / 100 * 1e3)
        faults = (resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0) / 500
        print(f"block {i}: {statistics.median(ts):.2f} ms/step, {faults:.2f} faults/step", flush=True)
        kept.append(torch.ones(pad * (i + 1)))  # moves the heap's free chunks


if __name__ == "__main__":
    main()
