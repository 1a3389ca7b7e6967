"""Each assignment method's decision cost: ms to pick every UAV's target once, for B envs at once.

    python benchmarks/assign.py [--run experiments/policies/table3/n6_smaddpg_vs_ddpg/seed0] [--B 1 1024] [--reps 20]

``learned`` is the run's global network (its greedy pointer decoding in every rotation of the agent order, one batch
of B * N on the device), ``index`` the same decoded in the index order only (``assign=index``); ``random``,
``nearest`` and ``hungarian`` are `evaluate assign=`'s rules (`smaddpg_trl.evaluate.set_assignment`): the nearest-free
greedy rule loops over the UAVs, Hungarian runs scipy's solver once per env on the host. Prints one line per (method,
B): the median and quartiles over ``--reps`` decisions, each on a fresh reset.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch

from smaddpg_trl.evaluate import set_assignment
from smaddpg_trl.policy import Policy

HERE = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--run", default=str(HERE / "experiments/policies/table3/n6_smaddpg_vs_ddpg/seed0"))
    p.add_argument("--B", type=int, nargs="+", default=[1, 1024])
    p.add_argument("--reps", type=int, default=20)
    p.add_argument("--methods", nargs="+", default=["learned", "index", "random", "nearest", "hungarian"])
    a = p.parse_args(argv)
    torch.set_num_threads(1)
    print(f"decision cost per assignment (ms), {a.run}, 1 thread, torch {torch.__version__}")
    for B in a.B:
        for m in a.methods:
            policy = Policy.load(Path(a.run), B, seed=0)[0]
            set_assignment(policy, m, seed=0)
            side = policy.algos["algo"]
            times = []
            with torch.no_grad():
                for _ in range(a.reps + 2):
                    td = policy.env.reset()
                    t0 = time.perf_counter()
                    side.choose_targets(td, False)
                    times.append(1000 * (time.perf_counter() - t0))
            q1, med, q3 = np.percentile(times[2:], [25, 50, 75])
            print(f"  B={B:<5d} {m:<10s} {med:9.3f} ms  ({q1:.3f}-{q3:.3f})  {1000 * med / B:9.2f} us per env")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
