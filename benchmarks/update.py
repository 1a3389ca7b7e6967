"""One training update (every side's local update, minibatch 1024: what each env step of training does) with each
loss backend, alternated in one process, beside its FLOPs and this machine's matmul rate.

    python benchmarks/update.py [--algos ddpg,maddpg,smaddpg] [--scales 6,12] [--repeats 20] [--fill 8]

The minibatches come from buffers filled by ``--fill`` rounds (64 envs x 40 steps each): a training run samples from
10^4-10^5 stored steps, and one round's 2,560 stay in cache and flatter the update.
"""

from __future__ import annotations

import argparse
import statistics
import time

from flops import matmul_rate, trainer, update_gflop

KINDS = ("compiled", "fused", "torchrl")


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--algos", default="ddpg,maddpg,smaddpg")
    p.add_argument("--scales", default="6,12")
    p.add_argument("--repeats", type=int, default=20, help="updates per timed block (5 blocks per backend)")
    p.add_argument("--fill", type=int, default=8, help="rounds of stored steps the minibatches come from")
    a = p.parse_args(argv)
    peak = max(matmul_rate().values())
    print(f"# one update, deception, minibatch 1024; medians of {a.repeats} updates x 5 alternations of the backends"
          f"\n\n| algo | N | ms compiled | ms fused (eager) | ms torchrl (DDPGLoss) | x torchrl | GFLOP | share of "
          f"the best matmul rate ({peak:.0f} GFLOP/s) |\n|---|---:|---:|---:|---:|---:|---:|---:|")
    for algo in a.algos.split(","):
        for n in map(int, a.scales.split(",")):
            trs = {k: trainer(algo, n, k, fill=a.fill) for k in KINDS}
            for tr in trs.values():
                for _ in range(3):
                    tr.update()  # the first one compiles
            gflop = update_gflop(trs["fused"])
            times: dict = {k: [] for k in KINDS}
            for blk in range(5):
                for k in KINDS if blk % 2 == 0 else KINDS[::-1]:
                    ts = []
                    for _ in range(a.repeats):
                        t = time.perf_counter()
                        trs[k].update()
                        ts.append(time.perf_counter() - t)
                    times[k].append(statistics.median(ts))
            c, f, r = (statistics.median(times[k]) for k in KINDS)
            print(f"| {algo} | {n} | {1e3 * c:.1f} | {1e3 * f:.1f} | {1e3 * r:.1f} | {r / c:.2f} | {gflop:.2f} "
                  f"| {gflop / c / peak:.0%} |")


if __name__ == "__main__":
    main()
