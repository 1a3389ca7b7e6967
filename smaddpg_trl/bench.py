"""Benchmarks that print figures (never timed tests).

    python -m smaddpg_trl.bench env [--quick] [--compile off|on|both] [--vmas-python PATH]

``env`` measures agent-steps/s of `UAVEnv.step` (the TorchRL call a trainer makes) for every
scenario, B in {1, 64, 1024, 4096} and N in {6, 12}, the peak memory of each configuration (each runs
in its own subprocess, so ``ru_maxrss`` is its own), the step time against N up to 48, and — with
``--vmas-python`` (a Python that has ``vmas`` installed, e.g. a separate venv) — VMAS's
``simple_adversary`` with 6 agents at B=1024 beside our ``deception``, alternated in one run to
cancel machine noise. Medians of 5 repeats; agent-steps count every policy-controlled agent
(cooperators + adversary, listeners + speaker).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

VMAS_SNIPPET = r"""
import json, resource, statistics, sys, time, torch, vmas
torch.set_num_threads(int(sys.argv[2]))
B = int(sys.argv[1])
env = vmas.make_env("simple_adversary", num_envs=B, device="cpu", continuous_actions=True, n_agents=6, seed=0)
env.reset()
acts = [torch.rand(B, 2) * 2 - 1 for _ in env.agents]
for _ in range(10):
    env.step(acts)
n = max(10, int(20000 / B))
times = []
for _ in range(5):
    t = time.perf_counter()
    for _ in range(n):
        env.step(acts)
    times.append((time.perf_counter() - t) / n)
dt = statistics.median(times)
print(json.dumps({"step_s": dt, "agents": len(env.agents), "rate": B * len(env.agents) / dt}))
"""


def _threads() -> int:
    return int(os.environ.get("SMADDPG_BENCH_THREADS", os.cpu_count() or 1))


def measure_env(scenario: str, B: int, N: int, compile: bool, min_time: float = 0.25) -> dict:
    """Agent-steps/s of env.step for one configuration (in this process)."""
    import resource

    import torch

    from smaddpg_trl.envs import make_env

    torch.set_num_threads(_threads())
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    env = make_env(scenario, num_envs=B, n_agents=N, max_agents=N, compile=compile, seed=0)
    n_agents = sum(g.size for g in env.groups)
    td = env.reset()
    act = env.full_action_spec.rand()
    t0 = time.perf_counter()
    for _ in range(3):  # warm-up (and compilation)
        td = env.step(td.update(act))["next"]
    warm = time.perf_counter() - t0
    t0 = time.perf_counter()
    td = env.step(td.update(act))["next"]
    one = time.perf_counter() - t0
    n = max(3, int(min_time / max(one, 1e-6)))
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(n):
            td = env.step(td.update(act))["next"]
        times.append((time.perf_counter() - t0) / n)
    dt = statistics.median(times)
    peak_mb = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0) / 1024
    return {"scenario": scenario, "B": B, "N": N, "agents": n_agents, "compile": compile, "step_ms": dt * 1e3,
            "rate": B * n_agents / dt, "peak_mb": peak_mb, "warmup_s": warm}


def _subprocess(args: list[str], python: str = sys.executable) -> dict:
    out = subprocess.run([python, *args], capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise RuntimeError(f"benchmark subprocess failed: {' '.join(args)}\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def _one(scenario: str, B: int, N: int, compile: bool) -> dict:
    return _subprocess(["-m", "smaddpg_trl.bench", "_one", scenario, str(B), str(N), str(int(compile))])


def _fmt_rate(r: float) -> str:
    return f"{r / 1e6:.2f}M" if r >= 1e6 else f"{r / 1e3:.0f}k"


def bench_env(quick: bool, compile_mode: str, vmas_python: str | None,
              parts: tuple[str, ...] = ("table", "scaling", "vmas")) -> None:
    from tqdm import tqdm

    scenarios = ["planning", "deception", "communication"]
    batches = [1, 64, 1024] if quick else [1, 64, 1024, 4096]
    scales = [6] if quick else [6, 12]
    modes = {"off": [False], "on": [True], "both": [False, True]}[compile_mode]
    configs = [(s, b, n, c) for s in scenarios for b in batches for n in scales for c in modes
               if not (c and b < 1024)]  # compiling only pays at large batch
    print(f"# env.step throughput — {time.strftime('%Y-%m-%d')}, {_threads()} threads, "
          f"torch {__import__('torch').__version__}, {os.uname().machine}")
    rows = [_one(*cfg) for cfg in tqdm(configs if "table" in parts else [], desc="env configs", leave=False)]
    if rows:
        print("\n| scenario | B | N | agents | compiled | ms/step | agent-steps/s | peak MB |")
        print("|---|---:|---:|---:|:---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r['scenario']} | {r['B']} | {r['N']} | {r['agents']} | {'yes' if r['compile'] else 'no'} | "
              f"{r['step_ms']:.2f} | {_fmt_rate(r['rate'])} | {r['peak_mb']:.0f} |")

    # step cost against N at fixed B (linear or better is the target)
    comp = modes[-1]
    ns = [6, 12, 24] if quick else [6, 12, 24, 48]
    scal = [_one("deception", 1024, n, comp) for n in tqdm(ns if "scaling" in parts else [], desc="N scaling",
                                                             leave=False)]
    if scal:
        print(f"\n| deception, B=1024, compiled={'yes' if comp else 'no'}: N | ms/step | time vs N=6 | N vs 6 |")
        print("|---:|---:|---:|---:|")
    for r in scal:
        print(f"| {r['N']} | {r['step_ms']:.2f} | {r['step_ms'] / scal[0]['step_ms']:.2f}x | {r['N'] / 6:.0f}x |")

    if vmas_python and "vmas" in parts:
        ours_c, ours_e, vm = [], [], []
        for _ in tqdm(range(3), desc="vs VMAS (alternating)", leave=False):
            vm.append(_subprocess(["-c", VMAS_SNIPPET, "1024", str(_threads())], python=vmas_python)["rate"])
            ours_e.append(_one("deception", 1024, 6, False)["rate"])
            if True in modes:
                ours_c.append(_one("deception", 1024, 6, True)["rate"])
        v = statistics.median(vm)
        print("\n| B=1024, 6 agents (+ adversary) | agent-steps/s (median of 3 alternated runs) | vs VMAS |")
        print("|---|---:|---:|")
        print(f"| VMAS simple_adversary (2D), raw env.step | {_fmt_rate(v)} | 1.00x |")
        ours = "smaddpg_trl deception (3D, 4 obstacles), EnvBase.step"
        for label, rates in (("eager", ours_e), ("compiled", ours_c)):
            if rates:
                r = statistics.median(rates)
                print(f"| {ours}, {label} | {_fmt_rate(r)} | {r / v:.2f}x |")


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "_one":
        s, b, n, c = argv[1], int(argv[2]), int(argv[3]), bool(int(argv[4]))
        print(json.dumps(measure_env(s, b, n, c)))
        return 0
    p = argparse.ArgumentParser(prog="python -m smaddpg_trl.bench", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("what", choices=["env"], help="what to benchmark")
    p.add_argument("--quick", action="store_true", help="fewer configurations")
    p.add_argument("--compile", choices=["off", "on", "both"], default="both",
                   help="torch.compile the step (B >= 1024 only)")
    p.add_argument("--vmas-python", default=None, help="a Python with vmas installed, to run VMAS beside us")
    p.add_argument("--parts", default="table,scaling,vmas", help="comma list of: table, scaling, vmas")
    a = p.parse_args(argv)
    parts = tuple(x.strip() for x in a.parts.split(","))
    bad = set(parts) - {"table", "scaling", "vmas"}
    if bad:
        p.error(f"--parts takes table, scaling, vmas; got {sorted(bad)}")
    bench_env(a.quick, a.compile, a.vmas_python, parts)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
