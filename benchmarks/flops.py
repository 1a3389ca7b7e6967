"""FLOPs of one training update, and this machine's matmul rate for the update's shapes.

    python benchmarks/flops.py [--algos ddpg,maddpg,smaddpg] [--scales 6,12]

`update_gflop` counts every matmul of one `Trainer.update` (every side's local update, forward + backward) with the
profiler's ``with_flops``; the trainer must compute its losses eagerly (`common.backend` ``fused``: the same
matmuls as the compiled losses, which the profiler cannot see into).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time

from common import backend, pinned, threads, train_config

MATMUL_OPS = ("aten::mm", "aten::addmm", "aten::bmm", "aten::baddbmm")


def update_gflop(trainer) -> float:
    """GFLOP of one `Trainer.update` (a real one: it moves the weights), the matmuls only (the profiler also counts
    elementwise products, which the matmul rate does not cover)."""
    from torch.profiler import ProfilerActivity, profile

    with profile(activities=[ProfilerActivity.CPU], with_flops=True) as prof:
        trainer.update()
    return sum(e.flops for e in prof.key_averages() if e.key in MATMUL_OPS) / 1e9


def matmul_rate(repeats: int = 30) -> dict[str, float]:
    """GFLOP/s of the matmul shapes one update is made of (median of ``repeats`` timings each)."""
    import torch

    shapes = {"7168x86 @ 86x64": ((7168, 86), (86, 64)), "6 x [1024x86 @ 86x64]": ((6, 1024, 86), (6, 86, 64)),
              "6 x [1024x64 @ 64x64]": ((6, 1024, 64), (6, 64, 64)), "1024x64 @ 64x64": ((1024, 64), (64, 64))}
    out = {}
    for name, (sa, sb) in shapes.items():
        a, b = torch.randn(*sa), torch.randn(*sb)
        for _ in range(3):
            a @ b
        ts = []
        for _ in range(repeats):
            t = time.perf_counter()
            a @ b
            ts.append(time.perf_counter() - t)
        out[name] = 2 * a.numel() * sb[-1] / statistics.median(ts) / 1e9
    return out


def trainer(algo: str, n: int, kind: str, scenario: str = "deception", fill: int = 2):
    """A trainer on the pinned work with ``kind`` losses whose buffers hold ``fill`` rounds (no updates yet)."""
    import torch

    from smaddpg_trl.trainer import Trainer

    torch.set_num_threads(threads())
    cfg = train_config([*pinned(algo), *backend(kind), f"scenario={scenario}", f"algo={algo}",
                        f"scenario.n_agents={n}", "trainer.progress=false", "trainer.warmup_frames=1000000000",
                        "trainer.compile_env=false"])
    tr = Trainer(cfg, tempfile.mkdtemp())
    for _ in range(fill):
        tr.run_round()  # fills the buffers (the warm-up is never reached: no updates)
    return tr


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--algos", default="ddpg,maddpg,smaddpg")
    p.add_argument("--scales", default="6,12")
    a = p.parse_args(argv)
    rates = matmul_rate()
    print("matmul rate (GFLOP/s): " + ", ".join(f"{k} {v:.0f}" for k, v in rates.items()))
    print("\n| algo | N | GFLOP per update (matmuls, forward + backward) |\n|---|---:|---:|")
    for algo in a.algos.split(","):
        for n in map(int, a.scales.split(",")):
            print(f"| {algo} | {n} | {update_gflop(trainer(algo, n, 'fused')):.2f} |")


if __name__ == "__main__":
    main()
