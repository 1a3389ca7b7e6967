"""Speed figures of this machine (printed, never asserted).

    python -m smaddpg_trl.bench env [--quick] [--compile off|on|both] [--device cpu|cuda]
    python -m smaddpg_trl.bench train [--rounds 3] [--algos ddpg,maddpg,smaddpg] [--scales 6,12] [--compile on|off|both]
    python -m smaddpg_trl.bench checkpoint [--scales 6,12]

``env``: agent-steps/s of `UAVEnv.step` for every scenario at B = 64 and 1024, each in its own process. ``train``:
training frames/s of each algorithm on deception, with the time of each section of a round (the work `pinned`).
``checkpoint``: writing and reading ``last.pt`` with the replay buffers full. The step's cost against N, comparisons
with VMAS, BenchMARL or another checkout are in the repository's ``benchmarks/``."""

from __future__ import annotations

import argparse
import itertools
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import torch


def pinned(algo: str) -> list[str]:
    """The pinned work of ``bench train``: 2x64 MLPs, no policy average, MADDPG's plain joint critic input."""
    work = [f"{s}.{k}" for s in ("algo", "adversary_algo") for k in ("hidden=64", "policy_ema=null")]
    return work + (["algo.ego_critic=false"] if algo == "maddpg" else [])


def threads() -> int:
    return int(os.environ.get("SMADDPG_BENCH_THREADS", os.cpu_count() or 1))


def train_config(overrides: list[str]):
    """The composed training config. This module imports smaddpg_trl only inside its functions, so that
    ``benchmarks/`` can load it by path and measure another checkout's package with the same code."""
    from hydra import compose, initialize_config_dir

    import smaddpg_trl
    from smaddpg_trl.config import register_configs

    register_configs()
    conf = Path(smaddpg_trl.__file__).resolve().parents[1] / "conf"
    with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
        return compose("config", overrides=overrides)


def measure_env(scenario: str, B: int, N: int, compile: bool, min_time: float = 0.25, device: str = "cpu") -> dict:
    """Agent-steps/s of env.step (median of 5 timed blocks after 3 warm-up steps); ``peak_mb``: the growth of the
    process's peak RSS, or on CUDA the device's peak allocation."""
    from smaddpg_trl.envs import make_env

    torch.set_num_threads(threads())
    cuda = torch.device(device).type == "cuda"
    sync = (lambda: torch.cuda.synchronize(device)) if cuda else (lambda: None)  # a CUDA step is queued on return
    if cuda:
        torch.cuda.reset_peak_memory_stats(device)
        mem0 = torch.cuda.memory_allocated(device)
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    env = make_env(scenario, num_envs=B, n_agents=N, max_agents=N, compile=compile, seed=0, device=device)
    n_agents = sum(g.size for g in env.groups)
    td, act = env.reset(), env.full_action_spec.rand()
    t0 = time.perf_counter()
    for _ in range(3):  # warm-up (and compilation)
        td = env.step(td.update(act))["next"]
    sync()
    warm, t0 = time.perf_counter() - t0, time.perf_counter()
    td = env.step(td.update(act))["next"]
    sync()
    n = max(3, int(min_time / max(time.perf_counter() - t0, 1e-6)))
    times = []
    for _ in range(5):
        sync()
        t0 = time.perf_counter()
        for _ in range(n):
            td = env.step(td.update(act))["next"]
        sync()
        times.append((time.perf_counter() - t0) / n)
    dt = statistics.median(times)
    peak_mb = ((torch.cuda.max_memory_allocated(device) - mem0) / 2**20 if cuda
               else (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0) / 1024)
    return {"scenario": scenario, "B": B, "N": N, "agents": n_agents, "compile": compile, "step_ms": dt * 1e3,
            "rate": B * n_agents / dt, "peak_mb": peak_mb, "warmup_s": warm, "device": device}


def device_label(device: str) -> str:
    """The machine a table was measured on: threads and CPU, or the GPU's name."""
    if torch.device(device).type == "cuda":
        return f"{torch.cuda.get_device_name(device)} (CUDA {torch.version.cuda}), {threads()} CPU threads"
    return f"CPU ({os.uname().machine}), {threads()} threads"


def bench_env(quick: bool, modes: tuple[bool, ...], device: str = "cpu") -> None:
    mem = "peak GPU MB" if torch.device(device).type == "cuda" else "peak MB"
    print(f"# env.step throughput — {time.strftime('%Y-%m-%d')}, {device_label(device)}, torch {torch.__version__}")
    print(f"\n| scenario | B | N | agents | compiled | ms/step | agent-steps/s | {mem} | first 3 steps, s |")
    print("|---|---:|---:|---:|:---:|---:|---:|---:|---:|")
    sizes = itertools.product(("planning", "deception", "communication"), (64, 1024), (6,) if quick else (6, 12))
    for s, b, n in sizes:
        for c in modes if b >= 1024 else (False,):  # compiling pays at a large batch only
            call = f"measure_env({s!r}, {b}, {n}, {c}, device={device!r})"  # each in its own process
            cmd = [sys.executable, "-c", f"import json, smaddpg_trl.bench as m; print(json.dumps(m.{call}))"]
            out = subprocess.run(cmd, capture_output=True, text=True, check=False)
            if out.returncode:
                raise RuntimeError(f"benchmark subprocess failed: {call}\n{out.stderr[-2000:]}")
            r = json.loads(out.stdout.strip().splitlines()[-1])
            rate = f"{r['rate'] / 1e6:.2f}M" if r["rate"] >= 1e6 else f"{r['rate'] / 1e3:.0f}k"
            print(f"| {s} | {b} | {n} | {r['agents']} | {'yes' if c else 'no'} | {r['step_ms']:.2f} | {rate} "
                  f"| {r['peak_mb']:.0f} | {r['warmup_s']:.1f} |", flush=True)
    print("\nthe step's cost against N, paired with N = 6 in one process: "
          "python benchmarks/measure.py ratio --agents 48 [--layout clustered] [--compile] (in the repository)")


def bench_train(algos: list[str], scales: list[int], rounds: int, env_modes: tuple[bool, ...] = (True,)) -> dict:
    """Frames/s on deception of every (algo, N, env compiled or eager), timed once per alternation; the medians."""
    from smaddpg_trl.metrics import SECTIONS
    from smaddpg_trl.trainer import Trainer

    torch.set_num_threads(threads())
    print(f"# training speed — deception, 64 envs x 40 steps a round, 1 update (minibatch 1024) per env step for "
          f"every learner, {threads()} threads, torch {torch.__version__}, {time.strftime('%Y-%m-%d')}; medians "
          f"over {rounds} alternations")
    tmp, trainers, warm = tempfile.TemporaryDirectory(ignore_cleanup_errors=True), {}, {}  # removed on return
    for algo, n, comp in itertools.product(algos, scales, env_modes):
        cfg = train_config([*pinned(algo), "scenario=deception", f"algo={algo}", f"scenario.n_agents={n}",
                            "trainer.progress=false", "trainer.warmup_frames=2048",
                            f"trainer.compile_env={str(comp).lower()}"])
        trainers[algo, n, comp] = tr = Trainer(cfg, tmp.name)
        t = time.perf_counter()
        tr.run_round()  # fills the buffer past warm-up; the first updates (and env steps) compile
        tr.run_round()  # the adversary's first targets: the env's last graph
        warm[algo, n, comp] = time.perf_counter() - t
    fps, ups, sections = ({k: [] for k in trainers} for _ in range(3))
    for _ in range(rounds):
        for k, tr in trainers.items():
            t = time.perf_counter()
            r = tr.run_round()
            dt = time.perf_counter() - t
            fps[k].append(tr.B * tr.S / dt)
            ups[k].append(r["updates"] / dt)
            sections[k].append(r["time"])
    print("\n| algo | N | env step | frames/s (each alternation) | updates/s | ms / env step | "
          + " | ".join(f"ms {s}" for s in SECTIONS) + " | warm-up rounds, s (compiles) |")
    print("|---|---:|---|---:|---:|---:|" + "---:|" * len(SECTIONS) + "---:|")
    out = {}
    for (algo, n, comp), tr in trainers.items():
        k = algo, n, comp
        out[k] = f = statistics.median(fps[k])
        per = [1000 * statistics.median(r[s] for r in sections[k]) / tr.S for s in SECTIONS]
        cells = [algo, n, "compiled" if comp else "eager", f"{f:,.0f} ({', '.join(f'{v:,.0f}' for v in fps[k])})",
                 f"{statistics.median(ups[k]):.1f}", f"{1000 * tr.B / f:.1f}", *(f"{v:.1f}" for v in per),
                 f"{warm[k]:.1f}"]
        print("| " + " | ".join(map(str, cells)) + " |")
    return out


def bench_checkpoint(scales: list[int], repeats: int = 3) -> None:
    from smaddpg_trl.checkpoint import load_checkpoint
    from smaddpg_trl.trainer import Trainer

    torch.set_num_threads(threads())
    print(f"# checkpoint cost — deception, SMADDPG vs DDPG, replay buffers full (algo.buffer_size), "
          f"{time.strftime('%Y-%m-%d')}; medians of {repeats}")
    print("\n| N | last.pt | replay-<episode>.pt | write (s) | resume: read + load (s) | best.pt write (s) |")
    print("|---:|---:|---:|---:|---:|---:|")
    for n in scales:
        cfg = train_config(["scenario=deception", f"scenario.n_agents={n}", "trainer.updates_per_step=0",
                            "trainer.compile_env=false"])
        with tempfile.TemporaryDirectory(dir=os.getcwd(), prefix=".bench_ckpt_", ignore_cleanup_errors=True) as tmp:
            d = Path(tmp)  # in the working directory: on the disk a run writes to
            t = Trainer(cfg, d)
            t.run_round()
            for rb in (side.rb for side in t.sides.values()):  # fill to capacity by repeating the round's transitions
                while len(rb) < rb.storage.max_size:
                    rb.extend(rb.storage[: min(len(rb), rb.storage.max_size - len(rb))].clone())
            times = []
            for _ in range(repeats):
                clock = [time.perf_counter()]
                path = t.checkpoint("last.pt", replay=True)
                clock.append(time.perf_counter())
                state = load_checkpoint(path, "cpu")
                t.load_state_dict(state)
                t.load_replay(path, state)
                clock.append(time.perf_counter())
                t.checkpoint("best.pt")
                clock.append(time.perf_counter())
                times.append([b - a for a, b in zip(clock, clock[1:])])
            write, read, best = (statistics.median(col) for col in zip(*times))
            sizes = {p.name.split("-")[0]: p.stat().st_size / 2**20 for p in (d / "checkpoints").iterdir()}
            print(f"| {n} | {sizes['last.pt']:.1f} MiB | {sizes['replay']:.0f} MiB | {write:.2f} | {read:.2f} "
                  f"| {best:.3f} |")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m smaddpg_trl.bench", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("what", choices=["env", "train", "checkpoint"], help="what to measure")
    p.add_argument("--quick", action="store_true", help="env: N = 6 only")
    p.add_argument("--compile", choices=["off", "on", "both"], default=None,
                   help="the env step compiled, eager or both (env: both, at B = 1024 only; train: on)")
    p.add_argument("--device", default="cpu", help="env: where the world runs (cpu, cuda, cuda:1, ...)")
    p.add_argument("--rounds", type=int, default=3, help="train: timed rounds per configuration")
    p.add_argument("--algos", default="ddpg,maddpg,smaddpg", help="train: algorithms")
    p.add_argument("--scales", default="6,12", help="train, checkpoint: N values")
    a = p.parse_args(argv)
    modes = {"on": (True,), "off": (False,), "both": (False, True), None: None}[a.compile]
    scales = [int(x) for x in a.scales.split(",") if x.strip().isdigit()]
    if not scales or len(scales) != len(a.scales.split(",")):
        p.error(f"--scales takes comma-separated integers, got {a.scales!r}")
    if a.what == "env":
        from smaddpg_trl.envs import available_devices, device_problem

        if device_problem(a.device):
            p.error(f"--device: {a.device!r} is not a usable device; allowed here: {available_devices()}")
        bench_env(a.quick, modes or (False, True), a.device)
    elif a.what == "train":
        from smaddpg_trl.algos import ALGOS

        algos = [x for x in a.algos.split(",") if x]
        if set(algos) - set(ALGOS) or a.rounds < 1:
            p.error(f"--algos takes {sorted(ALGOS)}, --rounds >= 1")
        bench_train(algos, scales, a.rounds, modes or (True,))
    else:
        bench_checkpoint(scales)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
