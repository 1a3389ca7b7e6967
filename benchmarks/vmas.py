"""Our env step against VMAS's ``simple_adversary`` (6 agents + adversary, B = 1024), alternated in one sitting.

    python benchmarks/vmas.py --vmas-python ../anchor-bm/bin/python [--rounds 5] [--malloc keep|default] [--device cpu]

Each round runs every row once in its own process (VMAS in a Python that has it, ours in this one), the order
flipped every round; a row's ratio to VMAS is the median of the rounds' ratios, with its quartiles. Every process
gets the same allocator environment: ``--malloc keep`` (the default) sets glibc's
``MALLOC_MMAP_THRESHOLD_=33554432 MALLOC_TRIM_THRESHOLD_=268435456`` (freed memory kept for reuse) for all of them,
``default`` leaves glibc's defaults for all of them.
"""

from __future__ import annotations

import argparse
import statistics
import sys

from common import HERE, threads
from paired import alternate, ratio_stats, run

SNIPPET = r"""
import json, statistics, sys, time, torch, vmas
torch.set_num_threads(int(sys.argv[2]))
B, dev = int(sys.argv[1]), sys.argv[3]
sync = torch.cuda.synchronize if dev.startswith("cuda") else (lambda: None)
env = vmas.make_env("simple_adversary", num_envs=B, device=dev, continuous_actions=True, n_agents=6, seed=0)
env.reset()
acts = [torch.rand(B, 2, device=dev) * 2 - 1 for _ in env.agents]
for _ in range(10):
    env.step(acts)
n, times = max(10, int(20000 / B)), []
for _ in range(5):
    sync()
    t = time.perf_counter()
    for _ in range(n):
        env.step(acts)
    sync()
    times.append((time.perf_counter() - t) / n)
print(json.dumps({"rate": B * len(env.agents) / statistics.median(times)}))
"""
MALLOC = {"keep": {"MALLOC_MMAP_THRESHOLD_": str(32 << 20), "MALLOC_TRIM_THRESHOLD_": str(256 << 20)}, "default": {}}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--vmas-python", required=True, help="a Python with vmas installed (its own venv)")
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--malloc", choices=sorted(MALLOC), default="keep")
    p.add_argument("--device", default="cpu")
    a = p.parse_args(argv)
    env = {**MALLOC[a.malloc], "PYTHONPATH": str(HERE)}
    ours = [sys.executable, str(HERE / "benchmarks" / "measure.py"), "env", "--batch", "1024", "--agents", "6",
            "--device", a.device]
    rows = {"VMAS simple_adversary (2D), env.step": [a.vmas_python, "-c", SNIPPET, "1024", str(threads()), a.device],
            "smaddpg_trl deception (3D, 4 obstacles), eager": ours,
            "smaddpg_trl deception, compiled": [*ours, "--compile"]}
    got = alternate([lambda c=c: run(c, env) for c in rows.values()], a.rounds)
    rates = [[g["rate"] for g in side] for side in got]
    print(f"# B = 1024, 6 agents + adversary, {a.device}, {threads()} threads; {a.rounds} alternated rounds; "
          f"allocator of every process: {MALLOC[a.malloc] or 'glibc defaults'}")
    print("\n| row | agent-steps/s (median) | vs VMAS (median of the rounds' ratios) | quartiles | each round |")
    print("|---|---:|---:|---|---|")
    for name, r in zip(rows, rates):
        ratio, q1, q3 = ratio_stats(r, rates[0])
        each = " ".join(f"{x / y:.2f}" for x, y in zip(r, rates[0]))
        print(f"| {name} | {statistics.median(r) / 1e3:,.0f}k | {ratio:.2f}x | {q1:.2f}–{q3:.2f} | {each} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
