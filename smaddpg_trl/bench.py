"""Benchmarks that print figures (never timed tests).

    python -m smaddpg_trl.bench env [--quick] [--compile off|on|both] [--vmas-python PATH]
                                    [--parts table,scaling,ratio,vmas] [--device cpu|cuda]
    python -m smaddpg_trl.bench train [--rounds 3] [--algos ddpg,maddpg,smaddpg] [--scales 6,12]
                                      [--benchmarl-python ../anchor-bm/bin/python]
    python -m smaddpg_trl.bench update [--rounds 20] [--algos ddpg,maddpg,smaddpg] [--scales 6,12]
    python -m smaddpg_trl.bench checkpoint [--scales 6,12]
    python -m smaddpg_trl.bench decide [--scenario planning]
    python -m smaddpg_trl.bench env-ab --against REV [--scenario deception] [--batch 1024] [--agents 6]
                                                [--layout reset|clustered] [--device cpu|cuda]
    python -m smaddpg_trl.bench flight [--updates 3000] [--assign nearest|random] [--reward-scale 1]
                                       [--world r_arr=1,n_obstacles=0] [--per-agent]

``train`` measures training frames/s and updates/s of each algorithm on ``deception`` (64 envs, one
update of minibatch 1024 per env step: 64 frames per update, the anchor's ratio is 60) after a
warm-up round, and TorchRL's `Collector` against the trainer's lean rollout (collection only). Beside each row:
the local update's FLOPs (`update_gflop`) and its rate in the loop against this machine's matmul rate (measured
before and after the timed rounds); with the anchor, what 2.5x BenchMARL leaves for an env step against what the
update's matmuls alone need at the best rate measured.

``update`` times one local update of every side (minibatch 1024; what each training env step does) with
the compiled fused losses (the default at this minibatch), the eager fused losses and TorchRL's `DDPGLoss`,
alternated in one process, counts its matmul FLOPs (forward +
backward, the profiler's ``with_flops``) and prints the rate beside this machine's
matmul rate for the update's shapes.

``checkpoint`` measures what exact resume costs: writing ``last.pt`` + the replay buffers filled to
their capacity (deception, the default algorithms), the file sizes, and reading them back.

``env-ab`` compares the env step of this tree with the one of git revision ``REV`` **in one process**: both
``smaddpg_trl/envs`` packages are copied side by side into a temporary directory (the package imports only
relatively), each builds its env (compiled, eager or both: ``--compile``), and blocks of steps alternate between them
(``--blocks`` of ``--rounds`` x 5 steps, the order flipped every block; ``--layout clustered``: every timed step
from the same `clustered_layout` state, restored untimed); it prints both medians, the median of the
paired new / old ratios with its quartiles, and the largest difference of their outputs after the same actions. On a
machine whose step time moves ±30% between processes, this is the comparison that resolves a 5% change.

``env`` measures agent-steps/s of `UAVEnv.step` (the TorchRL call a trainer makes) for every
scenario, B in {1, 64, 1024, 4096} and N in {6, 12}, the peak memory of each configuration (each runs
in its own subprocess, so ``ru_maxrss`` is its own), the step time against N up to 256 at B = 64 and 1024
(where the all-pairs tables stay under 4 GB) and on a clustered layout at B = 1024 (`clustered_layout`), the same
ratios at N = 48 and 256 measured in one process in alternating blocks (``ratio``: `bench_env_ratio`), and — with
``--vmas-python`` (a Python that has ``vmas`` installed, e.g. a separate venv) — VMAS's
``simple_adversary`` with 6 agents at B=1024 beside our ``deception``, alternated in one run
(``--rounds``, default 5, each row once a round in an order flipped every round; each row's ratio to VMAS is the
median of the rounds' ratios, printed with its quartiles and every round's). Medians of 5 repeats; agent-steps count
every policy-controlled agent (cooperators + adversary, listeners + speaker). ``--device cuda`` runs all of it (VMAS
too) on the GPU: the clock is read after `torch.cuda.synchronize`, and the memory columns are the GPU's peak allocation
(`torch.cuda.max_memory_allocated`) instead of the process's RSS; ``experiments/cuda_table.sh`` is the whole GPU
table in one prepared command for a lent machine.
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
B, dev = int(sys.argv[1]), sys.argv[3] if len(sys.argv) > 3 else "cpu"
sync = torch.cuda.synchronize if dev.startswith("cuda") else (lambda: None)
env = vmas.make_env("simple_adversary", num_envs=B, device=dev, continuous_actions=True, n_agents=6, seed=0)
env.reset()
acts = [torch.rand(B, 2, device=dev) * 2 - 1 for _ in env.agents]
for _ in range(10):
    env.step(acts)
n = max(10, int(20000 / B))
times = []
for _ in range(5):
    sync()
    t = time.perf_counter()
    for _ in range(n):
        env.step(acts)
    sync()
    times.append((time.perf_counter() - t) / n)
dt = statistics.median(times)
print(json.dumps({"step_s": dt, "agents": len(env.agents), "rate": B * len(env.agents) / dt}))
"""


def _threads() -> int:
    return int(os.environ.get("SMADDPG_BENCH_THREADS", os.cpu_count() or 1))


def _sync(device: str):
    """What to call before reading the clock: a CUDA step is queued, not done, when ``env.step`` returns."""
    import torch

    return (lambda: torch.cuda.synchronize(device)) if torch.device(device).type == "cuda" else (lambda: None)


def clustered_points(world, gen):
    """Positions [3, E, B] of every body of every env in one of three tight balls (centres uniform in the arena, 4 m
    spread): the crowded layout of the scaling table and of ``tests/envs/test_spatial.py`` (issue 12: random and
    clustered layouts)."""
    import torch

    lo, span = (world.center - world.half).view(3, 1, 1), (2 * world.half).view(3, 1, 1)
    c = lo + span * torch.rand(3, 3, world.B, generator=gen)  # three centres per env
    pick = torch.randint(0, 3, (world.E, world.B), generator=gen)
    return torch.gather(c, 1, pick.unsqueeze(0).expand(3, -1, -1)) + 4.0 * torch.randn(world.p.shape, generator=gen)


def clustered_layout(world, gen) -> None:
    """`clustered_points` with random velocities, the geometry recomputed."""
    import torch

    world.p = clustered_points(world, gen).to(world.p)
    world.v = torch.randn(world.v.shape, generator=gen).to(world.v)
    world.geometry()


def clustered_restorer(env):
    """Put ``env``'s world in the `clustered_layout` (seed 0) and return a function that restores that state (untimed:
    the contacts spread a cluster within a few steps, so every timed step starts from it)."""
    import torch

    w = env.world
    clustered_layout(w, torch.Generator(device="cpu").manual_seed(0))
    p0, v0 = w.p.clone(), w.v.clone()

    def restore() -> None:
        w.p, w.v = p0.clone(), v0.clone()
        w.geometry(visibility=False)

    return restore


def measure_env(scenario: str, B: int, N: int, compile: bool, min_time: float = 0.25, layout: str = "reset",
                device: str = "cpu") -> dict:
    """Agent-steps/s of env.step for one configuration (in this process). ``layout="clustered"``: every timed step
    starts from the same `clustered_layout` state (restored between steps, untimed: the contacts spread a cluster
    within a few steps). On CUDA the clock is read after a synchronize and ``peak_mb`` is the device memory the
    configuration allocated at its peak (`torch.cuda.max_memory_allocated`); on the CPU it is the growth of the
    process's peak RSS."""
    import resource

    import torch

    from smaddpg_trl.envs import make_env

    torch.set_num_threads(_threads())
    cuda, sync = torch.device(device).type == "cuda", _sync(device)
    if cuda:
        torch.cuda.reset_peak_memory_stats(device)
        mem0 = torch.cuda.memory_allocated(device)
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    env = make_env(scenario, num_envs=B, n_agents=N, max_agents=N, compile=compile, seed=0, device=device)
    n_agents = sum(g.size for g in env.groups)
    td = env.reset()
    act = env.full_action_spec.rand()
    t0 = time.perf_counter()
    for _ in range(3):  # warm-up (and compilation)
        td = env.step(td.update(act))["next"]
    sync()
    warm = time.perf_counter() - t0
    t0 = time.perf_counter()
    td = env.step(td.update(act))["next"]
    sync()
    one = time.perf_counter() - t0
    n = max(3, int(min_time / max(one, 1e-6)))
    times = []
    if layout == "clustered":
        restore = clustered_restorer(env)
        for _ in range(5 * n):
            restore()
            sync()
            t0 = time.perf_counter()
            td = env.step(td.update(act))["next"]
            sync()
            times.append(time.perf_counter() - t0)
    else:
        for _ in range(5):
            sync()
            t0 = time.perf_counter()
            for _ in range(n):
                td = env.step(td.update(act))["next"]
            sync()
            times.append((time.perf_counter() - t0) / n)
    dt = statistics.median(times)
    if cuda:
        peak_mb = (torch.cuda.max_memory_allocated(device) - mem0) / 2**20
    else:
        peak_mb = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0) / 1024
    return {"scenario": scenario, "B": B, "N": N, "agents": n_agents, "compile": compile, "step_ms": dt * 1e3,
            "rate": B * n_agents / dt, "peak_mb": peak_mb, "warmup_s": warm, "layout": layout, "device": device}


def _subprocess(args: list[str], python: str = sys.executable, env: dict | None = None) -> dict:
    out = subprocess.run([python, *args], capture_output=True, text=True, check=False,
                         env=None if env is None else {**os.environ, **env})
    if out.returncode != 0:
        raise RuntimeError(f"benchmark subprocess failed: {' '.join(args)}\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


PAIR_TABLE_CAP_GB = 4.0
"""The scaling table skips a configuration whose all-pairs tables would pass this (issue 12's memory bound)."""


def pair_table_gb(B: int, N: int, n_obstacles: int = 4) -> float:
    """The world's pair tables in GB for deception at N (U = N + 1 UAVs, E = U + obstacles + N landmarks): ``dist``
    and ``gap`` [U, E, B], and where they are built in one pass (`world.ONE_PASS`) also ``rel`` [3, U, E, B] and the
    contact force's [3, U, U + O, B] product; 0 past `world.ONE_PASS` entries, where the world keeps none
    (`world.STREAM`: `envs.streamed`'s kernels)."""
    from smaddpg_trl.envs import world

    U = N + 1
    E = U + n_obstacles + N
    one_pass = U * E * B <= world.ONE_PASS
    if not one_pass and world.STREAM:
        return 0.0
    vectors = 3 * E + 3 * (U + n_obstacles) if one_pass else 0
    return 4 * B * U * (2 * E + vectors) / 1e9


def _one(scenario: str, B: int, N: int, compile: bool, layout: str = "reset", env: dict | None = None,
         device: str = "cpu") -> dict:
    return _subprocess(["-m", "smaddpg_trl.bench", "_one", scenario, str(B), str(N), str(int(compile)), layout,
                        device], env=env)


GLIBC_DEFAULTS = {"SMADDPG_TRL_MALLOC": "off"}
"""Our env on glibc's default malloc settings (`envs.memory`)."""


def keep_freed_env() -> dict:
    """`envs.memory`'s settings for a process that does not import us (VMAS's side), through glibc's variables."""
    return {"MALLOC_MMAP_THRESHOLD_": str(32 << 20), "MALLOC_TRIM_THRESHOLD_": str(256 << 20)}


def _fmt_rate(r: float) -> str:
    return f"{r / 1e6:.2f}M" if r >= 1e6 else f"{r / 1e3:.0f}k"


def device_unavailable(device: str) -> str | None:
    """Why ``device`` cannot run the world here (None where it can), naming the allowed values (`make_env`'s check)."""
    import torch

    from smaddpg_trl.envs import available_devices, device_problem

    try:
        torch.device(device)
    except (RuntimeError, ValueError):
        return f"{device!r} is not a device name; allowed here: {available_devices()}"
    if device_problem(device) is None:
        return None
    return f"{device!r} is not available; allowed here: {available_devices()}"


def device_label(device: str) -> str:
    """The machine a table was measured on: threads and CPU, or the GPU's name."""
    import torch

    if torch.device(device).type == "cuda":
        return f"{torch.cuda.get_device_name(device)} (CUDA {torch.version.cuda}), {_threads()} CPU threads"
    return f"CPU ({os.uname().machine}), {_threads()} threads"


def bench_env(quick: bool, compile_mode: str, vmas_python: str | None,
              parts: tuple[str, ...] = ("table", "scaling", "vmas"), device: str = "cpu", vmas_rounds: int = 5) -> None:
    import torch
    from tqdm import tqdm

    cuda = torch.device(device).type == "cuda"
    mem = "peak GPU MB" if cuda else "peak MB"

    scenarios = ["planning", "deception", "communication"]
    batches = [1, 64, 1024] if quick else [1, 64, 1024, 4096]
    scales = [6] if quick else [6, 12]
    modes = {"off": [False], "on": [True], "both": [False, True]}[compile_mode]
    configs = [(s, b, n, c) for s in scenarios for b in batches for n in scales for c in modes
               if not (c and b < 1024)]  # compiling only pays at large batch
    print(f"# env.step throughput — {time.strftime('%Y-%m-%d')}, {device_label(device)}, "
          f"torch {torch.__version__}")
    rows = [_one(*cfg, device=device) for cfg in tqdm(configs if "table" in parts else [], desc="env configs",
                                                      leave=False)]
    if rows:
        print(f"\n| scenario | B | N | agents | compiled | ms/step | agent-steps/s | {mem} |")
        print("|---|---:|---:|---:|:---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r['scenario']} | {r['B']} | {r['N']} | {r['agents']} | {'yes' if r['compile'] else 'no'} | "
              f"{r['step_ms']:.2f} | {_fmt_rate(r['rate'])} | {r['peak_mb']:.0f} |")

    # step cost against N (linear or better is the target), B = 64 and 1024 where the all-pairs tables fit
    comp = modes[-1]
    ns = [6, 12, 24] if quick else [6, 12, 24, 48, 96, 256]
    grid = [(b, n) for b in (64, 1024) for n in ns]
    grid += [(1024, n, "clustered") for n in ns]  # the crowded layout (`clustered_layout`), at the large batch
    scal = {cfg: _one("deception", cfg[0], cfg[1], comp, *cfg[2:], device=device)
            if pair_table_gb(*cfg[:2]) <= PAIR_TABLE_CAP_GB
            else None for cfg in tqdm(grid if "scaling" in parts else [], desc="N scaling", leave=False)}
    if scal:
        print(f"\n| deception, compiled={'yes' if comp else 'no'}: N | N vs 6 | B = 64: ms/step | vs N=6 | {mem} "
              f"| first 3 steps, s | B = 1024: ms/step | vs N=6 | {mem} | first 3 steps, s "
              "| B = 1024, clustered: ms/step | vs N=6 clustered |")
        print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for n in ns if scal else []:
        cells = []
        for key in ((64, n), (1024, n), (1024, n, "clustered")):
            r, r6 = scal[key], scal[(key[0], 6, *key[2:])]
            if not r:
                cells += [f"not run (pair tables ~{pair_table_gb(*key[:2]):.1f} GB)"] + [""] * (3 - len(key[2:]) * 2)
                continue
            cells += [f"{r['step_ms']:.2f}", f"{r['step_ms'] / r6['step_ms']:.1f}x"]
            if len(key) == 2:
                cells += [f"{r['peak_mb']:.0f}", f"{r['warmup_s']:.1f}"]
        print(f"| {n} | {n / 6:.0f}x | " + " | ".join(cells) + " |")

    if "ratio" in parts:
        bench_env_ratio((48, 256) if not quick else (24,), tuple(modes), device=device)

    if vmas_python and "vmas" in parts:
        # each side also on the other's allocator settings: ours keeps freed memory for reuse (`envs.memory`), which
        # VMAS's process, importing nothing of ours, does not; the glibc-defaults rows show what that setting is worth
        # (on CUDA the host's malloc is out of the step: those rows are left out)
        def vmas(env: dict | None = None) -> float:
            return _subprocess(["-c", VMAS_SNIPPET, "1024", str(_threads()), device], python=vmas_python,
                               env=env)["rate"]

        runs = {"vmas": vmas, "vmas kept": lambda: vmas(keep_freed_env()),
                "eager": lambda: _one("deception", 1024, 6, False, device=device)["rate"]}
        if True in modes:
            runs["compiled"] = lambda: _one("deception", 1024, 6, True, device=device)["rate"]
            runs["compiled glibc"] = lambda: _one("deception", 1024, 6, True, env=GLIBC_DEFAULTS)["rate"]
        if cuda:
            del runs["vmas kept"], runs["compiled glibc"]
        # each round runs every row once, in an order flipped every round; a row's ratio to VMAS is taken round by
        # round (this VM's speed can switch between rounds, every process at once: experiments/step_drift.py)
        rates: dict[str, list[float]] = {k: [] for k in runs}
        for rnd in tqdm(range(vmas_rounds), desc="vs VMAS (alternating)", leave=False):
            for k in list(runs) if rnd % 2 == 0 else list(runs)[::-1]:
                rates[k].append(runs[k]())
        med = {k: statistics.median(v) for k, v in rates.items()}
        print(f"\n| B=1024, 6 agents (+ adversary), {device} | agent-steps/s (median of {vmas_rounds} alternated "
              "rounds) | vs VMAS (median of the rounds' ratios) | quartiles | each round |")
        print("|---|---:|---:|---|---|")
        ours = "smaddpg_trl deception (3D, 4 obstacles), EnvBase.step"
        labels = {"vmas": "VMAS simple_adversary (2D), raw env.step",
                  "vmas kept": "VMAS, glibc malloc set as ours (MALLOC_MMAP/TRIM_THRESHOLD_)",
                  "eager": f"{ours}, eager", "compiled": f"{ours}, compiled",
                  "compiled glibc": f"{ours}, compiled, glibc's default malloc (SMADDPG_TRL_MALLOC=off)"}
        for k, r in med.items():
            ratio, q1, q3 = paired(rates[k], rates["vmas"])
            each = " ".join(f"{a / b:.2f}" for a, b in zip(rates[k], rates["vmas"]))
            print(f"| {labels[k]} | {_fmt_rate(r)} | {ratio:.2f}x | {q1:.2f}–{q3:.2f} | {each} |")


def paired(new: list[float], old: list[float]) -> tuple[float, float, float]:
    """Median and quartiles of the block-by-block ratios new / old of two alternated measurements (`bench_env_ab`,
    `bench_env_ratio`): the pairing cancels the machine's drift between blocks."""
    r = sorted(n / o for n, o in zip(new, old))
    return statistics.median(r), r[len(r) // 4], r[(3 * len(r)) // 4]


def bench_env_ratio(ns: tuple[int, ...], modes: tuple[bool, ...], blocks: int = 9, B: int = 1024,
                    device: str = "cpu") -> list[dict]:
    """Issue 12's scaling ratios measured **in one process**: deception at N = 6 and at each N of ``ns`` (B = 1024,
    reset and clustered layouts) built side by side and stepped in alternating blocks (the order flipped every
    block; each block starts with one untimed step, so no env is timed on the caches the other left), the ratio of
    each block's median steps to the N = 6 block beside it. Separate processes minutes apart (the ``scaling`` part)
    carry this machine's drift (±30%) into every ratio; paired blocks cancel most of it."""
    import resource

    import torch

    from smaddpg_trl.envs import make_env

    torch.set_num_threads(_threads())
    sync = _sync(device)
    reps = {6: 12, 12: 8, 24: 4, 48: 3}  # timed steps per block (one step past N = 48: ~1 s)
    print(f"\n# step cost against N, deception, B = {B}, {device_label(device)}: {blocks} paired blocks in one "
          "process\n"
          "\n| step | layout | N | ms/step (median) | N = 6 ms/step | ratio to N = 6 (median, quartiles) | N vs 6 |")
    print("|---|---|---:|---:|---:|---|---:|")
    rows = []
    for comp in modes:
        for layout in ("reset", "clustered"):
            envs, state = {}, {}
            for n in (6, *ns):
                env = make_env("deception", num_envs=B, n_agents=n, max_agents=n, compile=comp, seed=0,
                               device=device)
                td, act = env.reset(), env.full_action_spec.rand()
                for _ in range(3):  # warm-up (and compilation)
                    td = env.step(td.update(act))["next"]
                envs[n], state[n] = env, [td, act, clustered_restorer(env) if layout == "clustered" else None]
            times: dict = {n: [] for n in envs}
            for blk in range(blocks):
                for n in (list(envs) if blk % 2 else list(envs)[::-1]):
                    env, st = envs[n], state[n]
                    ts = []
                    for i in range(1 + reps.get(n, 1)):
                        if st[2] is not None:
                            st[2]()
                        sync()
                        t0 = time.perf_counter()
                        st[0] = env.step(st[0].update(st[1]))["next"]
                        sync()
                        if i:  # the first step of a block is untimed
                            ts.append(time.perf_counter() - t0)
                    times[n].append(statistics.median(ts))
            for n in ns:
                ratio, q1, q3 = paired(times[n], times[6])
                row = {"compile": comp, "layout": layout, "N": n, "ms": 1000 * statistics.median(times[n]),
                       "ms6": 1000 * statistics.median(times[6]), "ratio": ratio, "q1": q1, "q3": q3}
                rows.append(row)
                print(f"| {'compiled' if comp else 'eager'} | {layout} | {n} | {row['ms']:.1f} | {row['ms6']:.2f} "
                      f"| **{ratio:.1f}x** ({q1:.1f}–{q3:.1f}) | {n / 6:.1f}x |")
            del envs, state
    print(f"\npeak RSS of the process {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024 ** 2:.2f} GB"
          + (f", peak GPU memory {torch.cuda.max_memory_allocated(device) / 2**30:.2f} GB"
             if torch.device(device).type == "cuda" else ""))
    return rows


def bench_env_ab(against: str, scenario: str, B: int, N: int, modes: tuple[bool, ...], blocks: int = 21,
                 steps: int = 15, layout: str = "reset", device: str = "cpu") -> list[dict]:
    """`env-ab` (see the module docstring): this tree's env step against revision ``against``'s, in one process.
    ``layout="clustered"``: every timed step starts from the same `clustered_layout` state (restored untimed)."""
    import importlib
    import shutil
    import tempfile

    import torch

    from smaddpg_trl.cli import UserError

    torch.set_num_threads(_threads())
    sync = _sync(device)
    here = os.path.dirname(os.path.abspath(__file__))
    root = tempfile.mkdtemp(prefix="smaddpg_ab_")
    try:
        tar = subprocess.run(["git", "-C", os.path.dirname(here), "archive", against, "smaddpg_trl/envs"],
                             capture_output=True, check=False)
        if tar.returncode != 0:
            raise UserError(f"--against: git cannot read smaddpg_trl/envs at {against!r} "
                            f"({tar.stderr.decode(errors='replace').strip()[:200]})")
        subprocess.run(["tar", "-x", "-C", root], input=tar.stdout, check=True)
        # package names unique to this call (the temp dir's own name): a second call in one process must not get the
        # first call's modules back from `sys.modules`
        tag = os.path.basename(root).removeprefix("smaddpg_ab_")
        old_name, new_name = f"ab_old_{tag}", f"ab_new_{tag}"
        shutil.move(os.path.join(root, "smaddpg_trl", "envs"), os.path.join(root, old_name))
        shutil.copytree(os.path.join(here, "envs"), os.path.join(root, new_name),
                        ignore=shutil.ignore_patterns("__pycache__"))
        # each copy registers its custom ops (`streamed`, `world.selected_contact`) under its own namespace: a second
        # `torch.library.custom_op` of one name silently replaces the first everywhere, old copy included
        for name in (old_name, new_name):
            for dirpath, _, files in os.walk(os.path.join(root, name)):
                for f in files:
                    if f.endswith(".py"):
                        path = os.path.join(dirpath, f)
                        with open(path, encoding="utf-8") as fh:
                            text = fh.read()
                        if '"smaddpg_trl::' in text:
                            with open(path, "w", encoding="utf-8") as fh:
                                fh.write(text.replace('"smaddpg_trl::', f'"{name}::'))
        sys.path.insert(0, root)
        try:
            mods = [importlib.import_module(n) for n in (old_name, new_name)]
        except ImportError as e:  # (an envs package that reaches outside itself at import time)
            raise UserError(f"--against: smaddpg_trl/envs at {against!r} does not import on its own ({e})") from None
        rows = []
        for compile in modes:
            envs = [m.make_env(scenario, num_envs=B, n_agents=N, max_agents=N, compile=compile, seed=0, device=device)
                    for m in mods]
            act = envs[0].full_action_spec.rand()
            tds = [e.reset() for e in envs]
            for _ in range(4):  # warm-up (and compilation), the same actions for both
                tds = [e.step(td.update(act))["next"] for e, td in zip(envs, tds)]
            diff = max((tds[0][k].float() - tds[1][k].float()).abs().max().item() for k in tds[0].keys(True, True))
            restore = [clustered_restorer(e) if layout == "clustered" else None for e in envs]
            times: list[list[float]] = [[], []]
            for b in range(blocks):
                for i in (0, 1) if b % 2 == 0 else (1, 0):
                    spent = 0.0
                    for _ in range(steps):
                        if restore[i] is not None:
                            restore[i]()
                        sync()
                        t0 = time.perf_counter()
                        tds[i] = envs[i].step(tds[i].update(act))["next"]
                        sync()
                        spent += time.perf_counter() - t0
                    times[i].append(spent / steps * 1e3)
            ratio, q1, q3 = paired(times[1], times[0])
            rows.append({"compile": compile, "old_ms": statistics.median(times[0]),
                         "new_ms": statistics.median(times[1]), "ratio": ratio, "q1": q1, "q3": q3, "max_diff": diff})
    finally:
        sys.path[:] = [x for x in sys.path if x != root]
        shutil.rmtree(root, ignore_errors=True)
    print(f"# env step, this tree vs {against}, in one process — {time.strftime('%Y-%m-%d %H:%M')}, "
          f"{device_label(device)}; {scenario}, B = {B}, N = {N}, {layout} layout; {blocks} alternated blocks of "
          f"{steps} steps")
    print("\n| compiled | old ms/step | new ms/step | new / old (paired median) | quartiles | max output diff |")
    print("|:---:|---:|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {'yes' if r['compile'] else 'no'} | {r['old_ms']:.3f} | {r['new_ms']:.3f} | {r['ratio']:.3f} | "
              f"{r['q1']:.3f}–{r['q3']:.3f} | {r['max_diff']:.3g} |")
    return rows


def bench_flight(updates: int, scenario: str, per_agent: bool, assign: str = "nearest", reward_scale: float = 1.0,
                 world: dict | None = None, num_envs: int = 64, n_agents: int = 6) -> None:
    """Learnability of the world: the local DDPG network learning goal-conditioned flight.

    Goals are each UAV's nearest landmark (``assign="nearest"``: nothing assigned) or a random
    one-to-one assignment drawn per episode (``"random"``); the reward is the flight reward (eq. 20
    w.r.t. that landmark) times ``reward_scale``; one update of minibatch 1024 per env step of `num_envs` envs,
    Adam 1e-3, γ 0.95, τ 0.01, Gaussian exploration 0.3 -> 0.05. Prints the final-step arrival
    rate against updates and wall time (the calibration in FIELD_NOTES: ~100% after ~2,500
    updates, ~11 s, for a simpler point-mass world).
    """
    import torch
    from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
    from torchrl.modules import AdditiveGaussianModule
    from torchrl.objectives import SoftUpdate

    from smaddpg_trl.envs import make_env
    from smaddpg_trl.modules.local import expand_done, make_actor, make_critic, make_ddpg_loss

    torch.set_num_threads(_threads())
    torch.manual_seed(0)
    env = make_env(scenario, num_envs=num_envs, n_agents=n_agents, max_agents=n_agents, seed=0, **(world or {}))
    obs_dim = env.full_observation_spec["agents", "observation"].shape[-1]
    L = env.world.L
    actor = make_actor(obs_dim, n_agents, share_params=not per_agent)
    critic = make_critic(obs_dim, n_agents, share_params=not per_agent)
    loss = make_ddpg_loss(actor, critic, gamma=0.95, reward_key="flight_reward")
    target = SoftUpdate(loss, tau=0.01)
    opt_a = torch.optim.Adam(loss.actor_network_params.flatten_keys().values(), lr=1e-3)
    opt_c = torch.optim.Adam(loss.value_network_params.flatten_keys().values(), lr=1e-3)
    noise = AdditiveGaussianModule(env.full_action_spec["agents", "action"], sigma_init=0.3, sigma_end=0.05,
                                   annealing_num_steps=updates, action_key=("agents", "action"))
    rb = TensorDictReplayBuffer(storage=LazyTensorStorage(200_000), batch_size=1024)
    keys = [("agents", "observation"), ("agents", "action"), ("agents", "mask"),
            ("next", "agents", "observation"), ("next", "agents", "mask"), ("next", "agents", "flight_reward"),
            ("next", "done"), ("next", "terminated")]
    td = env.reset()
    done_updates, t0, rows, arrivals = 0, time.perf_counter(), [], []
    report = max(updates // 10, 1)
    assignment = None
    while done_updates < updates:
        if assign == "random":
            fresh = (td["step_count"] == 0).view(-1, 1)
            perm = torch.argsort(torch.rand(num_envs, L), -1)[:, :n_agents]
            assignment = perm if assignment is None else torch.where(fresh, perm, assignment)
            td["agents", "target"] = assignment
        with torch.no_grad():
            td = noise(actor(td))
        td, nxt = env.step_and_maybe_reset(td)
        data = td.select(*keys)
        data["next", "agents", "flight_reward"] = data["next", "agents", "flight_reward"] * reward_scale
        rb.extend(expand_done(data))
        if td["next", "done"].any():
            arr = td["next", "agents", "arrived"].float()
            arrivals.append((arr.sum() / td["next", "agents", "mask"].sum()).item())
        td = nxt
        if len(rb) >= 4096:
            batch = rb.sample()
            out = loss(batch)  # the actor loss uses detached critic parameters: one backward for both
            opt_a.zero_grad()
            opt_c.zero_grad()
            (out["loss_actor"] + out["loss_value"]).backward()
            opt_a.step()
            opt_c.step()
            target.step()
            noise.step()
            done_updates += 1
            if done_updates % report == 0:
                rows.append((done_updates, time.perf_counter() - t0, arrivals[-1] if arrivals else float("nan")))
    print(f"# flight learnability — {scenario}, B={num_envs}, N={n_agents}, goals {assign}, reward x{reward_scale}, "
          f"world {world or 'defaults'}, {'per-agent' if per_agent else 'shared'} parameters, {_threads()} threads, "
          f"{time.strftime('%Y-%m-%d')}")
    print("\n| updates | wall s | final-step arrival (last episode batch) |\n|---:|---:|---:|")
    for u, t, a in rows:
        print(f"| {u} | {t:.0f} | {a:.0%} |")


ANCHOR = "benchmarl_maddpg_same_work.py"  # ../shared/anchors/: BenchMARL 1.5 MADDPG at our work size


# the pinned work of `bench train` / `bench update` (issue 10): 2x64 MLPs for every learner, whatever a yaml's default
# width (MADDPG's is 128 since session 9), and no greedy-policy average (BenchMARL keeps none); see `pinned`
PINNED = ["algo.hidden=64", "adversary_algo.hidden=64", "algo.policy_ema=null", "adversary_algo.policy_ema=null"]


def pinned(algo: str) -> list[str]:
    """`PINNED` for ``algo``: MADDPG also keeps its pre-session-10 critic layout (one joint input for every slot,
    `MADDPGConfig.ego_critic` off: the agent-centric copies cost n first-layer products instead of one)."""
    return PINNED + (["algo.ego_critic=false"] if algo == "maddpg" else [])


def _train_cfg(overrides: list[str]):
    from pathlib import Path

    from hydra import compose, initialize_config_dir

    from smaddpg_trl.config import register_configs

    register_configs()
    conf = str(Path(__file__).resolve().parents[1] / "conf")
    with initialize_config_dir(config_dir=conf, version_base="1.3"):
        return compose("config", overrides=overrides)


def _anchor_fps(python: str, script: str, n_agents: int, width: int) -> float:
    """Frames/s of the BenchMARL anchor (its own venv: its pins clash with ours), parsed from its last line."""
    out = subprocess.run([python, script, str(n_agents), str(width)], capture_output=True, text=True, check=True)
    line = [x for x in out.stdout.splitlines() if x.startswith("BENCHMARL")][-1]
    return float(line.rsplit("->", 1)[1].split()[0].replace(",", ""))


def bench_train(algos: list[str], scales: list[int], rounds: int, scenario: str = "deception",
                collector: bool = True, benchmarl_python: str | None = None, anchor: str | None = None,
                env_modes: tuple[bool, ...] = (True,)) -> None:
    """Training frames/s of every (algo, N), each timed once per alternation, with the time of each section of a
    round (`loop.run_round`'s act / env / store / update / global) per env step; ``env_modes``: the env's step
    compiled (what `TrainerConfig.compile_env`'s default gives a run of >= 10,000 env steps, ``make train``'s) and/or
    eager (shorter runs'), each a row. With
    ``benchmarl_python`` the anchor runs in each alternation too (2x64 and 2x256, N = 6 + 1 agents), so every ratio
    is of one sitting."""
    import tempfile

    import torch

    from smaddpg_trl.metrics import SECTIONS
    from smaddpg_trl.trainer import Trainer

    torch.set_num_threads(_threads())
    rates = [matmul_rate()]  # before and after the timed rounds: the rate moves with the machine's load
    print(f"# training speed — {scenario}, 64 envs x 40 steps a round, 1 update (minibatch 1024) per env step for "
          f"every learner, {_threads()} threads, torch {torch.__version__}, {time.strftime('%Y-%m-%d')}; medians "
          f"over {rounds} alternations" + (" with BenchMARL's MADDPG at the same work" if benchmarl_python else ""))
    tmp = tempfile.mkdtemp()
    trainers, warm = {}, {}
    for algo in algos:
        for n in scales:
            for comp in env_modes:
                cfg = _train_cfg([*pinned(algo), f"scenario={scenario}", f"algo={algo}", f"scenario.n_agents={n}",
                                  "trainer.progress=false", "trainer.warmup_frames=2048",
                                  f"trainer.compile_env={str(comp).lower()}"])
                trainers[algo, n, comp] = tr = Trainer(cfg, tmp)
                t = time.perf_counter()
                tr.run_round()  # fills the buffer past warm-up; the first updates (and env steps) compile
                tr.run_round()  # the adversary's first targets: the env's last graph
                warm[algo, n, comp] = time.perf_counter() - t
    gflop = {k: update_gflop(tr) for k, tr in trainers.items()}
    fps: dict = {k: [] for k in trainers}
    ups: dict = {k: [] for k in trainers}
    sections: dict = {k: [] for k in trainers}
    bm: dict = {64: [], 256: []}
    for _ in range(rounds):
        if benchmarl_python:
            for w in bm:
                bm[w].append(_anchor_fps(benchmarl_python, anchor, 6, w))
        for k, tr in trainers.items():
            t = time.perf_counter()
            r = tr.run_round()
            dt = time.perf_counter() - t
            fps[k].append(tr.B * tr.S / dt)
            ups[k].append(r["updates"] / dt)
            sections[k].append({**r["time"], "per_update": r["time"]["update"] / max(r["updates"], 1)})
    rates.append(matmul_rate())
    peak = max(max(r.values()) for r in rates)
    print("\nmatmul rate (GFLOP/s), before / after the timed rounds: " + " / ".join(_fmt_rates(r) for r in rates))
    ref = statistics.median(bm[64]) if benchmarl_python else None
    if ref:
        print(f"\nBenchMARL MADDPG, VMAS simple_adversary 6+1 agents, 40-step episodes, 60 frames per update of 1024: "
              f"2x64 {ref:,.0f} frames/s ({', '.join(f'{x:,.0f}' for x in bm[64])}), 2x256 "
              f"{statistics.median(bm[256]):,.0f} ({', '.join(f'{x:,.0f}' for x in bm[256])})")
    names = list(SECTIONS)
    per = {k: {name: 1000 * statistics.median(r[name] for r in sections[k]) / tr.S for name in names}
           for k, tr in trainers.items()}  # ms of each section an env step
    print("\n| algo | N | env step | frames/s (each alternation) | updates/s | ms / env step | "
          + " | ".join(f"ms {k}" for k in names) + " | x BenchMARL 2x64 | warm-up rounds, s (compiles) "
          "| GFLOP per update | update GFLOP/s (share of the best matmul rate) |")
    print("|---|---:|---|---:|---:|---:|" + "---:|" * len(names) + "---:|---:|---:|---:|")
    for (algo, n, comp), tr in trainers.items():
        k = algo, n, comp
        f = statistics.median(fps[k])
        x = f"{f / ref:.2f}" if ref else "–"
        each = ", ".join(f"{v:,.0f}" for v in fps[k])
        rate = gflop[k] / statistics.median(r["per_update"] for r in sections[k])
        print(f"| {algo} | {n} | {'compiled' if comp else 'eager'} | {f:,.0f} ({each}) "
              f"| {statistics.median(ups[k]):.1f} | {1000 * tr.B / f:.1f} | "
              + " | ".join(f"{v:.1f}" for v in per[k].values())
              + f" | {x} | {warm[k]:.1f} | {gflop[k]:.2f} | {rate:.0f} ({rate / peak:.0%}) |")
    if ref:
        budget = 1000 * 64 / (2.5 * ref)
        print(f"\n2.5x BenchMARL ({2.5 * ref:,.0f} frames/s) leaves {budget:.1f} ms an env step (64 frames); at the "
              f"best matmul rate of this run ({peak:.0f} GFLOP/s) each row's update alone needs:")
        for (algo, n, comp), g in gflop.items():
            other = sum(v for name, v in per[algo, n, comp].items() if name != "update")
            print(f"  {algo} N={n} ({'compiled' if comp else 'eager'} env): {1000 * g / peak:.1f} ms of matmuls "
                  f"(+ {other:.1f} ms measured in its other sections)")
    if collector and trainers:
        bench_collection(next(iter(trainers.values())), rounds)


def bench_collection(trainer, rounds: int) -> None:
    """Collection only (exploring policy, no learning): the trainer's lean loop against TorchRL's `Collector`."""
    from tensordict.nn import TensorDictSequential
    from torchrl.collectors import Collector

    B, S = trainer.B, trainer.S
    modules = []
    for side in trainer.sides.values():
        for lr in side.algo.learners.values():
            modules += [lr.actor, lr.noise]
    policy = TensorDictSequential(*modules)
    lean = []
    for _ in range(rounds + 1):
        t = time.perf_counter()
        trainer.run_round(learn=False)
        lean.append(B * S / (time.perf_counter() - t))
    col = Collector(trainer.env, policy, frames_per_batch=B * S, total_frames=B * S * (rounds + 1))
    rates, t = [], time.perf_counter()
    for _ in col:
        now = time.perf_counter()
        rates.append(B * S / (now - t))
        t = now
    col.shutdown()
    lean_fps, col_fps = statistics.median(lean[1:]), statistics.median(rates[1:])
    print(f"\ncollection only ({trainer.cfg.algo.name}, N={trainer.cfg.scenario.n_agents}): lean rollout "
          f"{lean_fps:,.0f} frames/s, torchrl Collector {col_fps:,.0f} frames/s (x{lean_fps / col_fps:.2f})")


def matmul_rate(repeats: int = 30) -> dict[str, float]:
    """GFLOP/s of the matmul shapes one update is made of (median of ``repeats`` timings each)."""
    import torch

    shapes = {"7168x86 @ 86x64 (mm)": ((7168, 86), (86, 64)),
              "6 x [1024x86 @ 86x64] (bmm)": ((6, 1024, 86), (6, 86, 64)),
              "6 x [1024x64 @ 64x64] (bmm)": ((6, 1024, 64), (6, 64, 64)),
              "1024x64 @ 64x64 (mm)": ((1024, 64), (64, 64))}
    out = {}
    for name, (sa, sb) in shapes.items():
        a, b = torch.randn(*sa), torch.randn(*sb)
        flop = 2 * a.numel() * sb[-1]
        for _ in range(3):
            a @ b
        ts = []
        for _ in range(repeats):
            t = time.perf_counter()
            a @ b
            ts.append(time.perf_counter() - t)
        out[name] = flop / statistics.median(ts) / 1e9
    return out


def update_gflop(tr) -> float:
    """GFLOP of one `Trainer.update` (every side's local update, forward + backward): the profiler's count of every
    matmul, on the eager fused path (the same matmuls as the compiled one, which the profiler cannot see into;
    FlopCounterMode's module tracker cannot walk TensorDictParams). The update is a real one (it moves the weights)."""
    from torch.profiler import ProfilerActivity, profile

    fused = [lr.fused for s in tr.sides.values() for lr in s.algo.learners.values() if lr.fused is not None]
    saved = [f._compiled for f in fused]
    for f in fused:
        f._compiled = None
    try:
        with profile(activities=[ProfilerActivity.CPU], with_flops=True) as prof:
            tr.update()
    finally:
        for f, c in zip(fused, saved):
            f._compiled = c
    # the profiler also counts elementwise mul / add: only the matmuls are compared with the matmul rate
    return sum(e.flops for e in prof.key_averages() if e.key in MATMUL_OPS) / 1e9


MATMUL_OPS = ("aten::mm", "aten::addmm", "aten::bmm", "aten::baddbmm")


def _fmt_rates(rates: dict[str, float]) -> str:
    return ", ".join(f"{k} {v:.0f}" for k, v in rates.items())


def bench_update(algos: list[str], scales: list[int], repeats: int, scenario: str = "deception",
                 fill: int = 8) -> None:
    """One local update of every side (what each env step of training does): its time with the fused losses
    (`smaddpg_trl.modules.fused`) compiled and eager, and with TorchRL's `DDPGLoss` (the reference), alternated in
    one process, its FLOPs (the profiler's count, forward + backward), and that rate against the machine's matmul
    rate. The minibatches come from buffers filled by ``fill`` rounds (64 envs x 40 steps each): a training run
    samples from 10^4-10^5 stored steps, and one round's 2,560 stay in cache and flatter the update."""
    import tempfile

    import torch

    from smaddpg_trl.trainer import Trainer

    torch.set_num_threads(_threads())
    rates = matmul_rate()
    print(f"# one update of every side — {scenario}, minibatch 1024, {_threads()} threads, torch {torch.__version__}, "
          f"{time.strftime('%Y-%m-%d')}; medians of {repeats} updates x 5 alternations (compiled fused, eager fused, "
          f"DDPGLoss); minibatches from {fill} rounds of stored steps\n\nmatmul rate (GFLOP/s): " + _fmt_rates(rates))
    peak = max(rates.values())
    print("\n| algo | N | ms per update, compiled (per group) | ms, eager fused | ms, DDPGLoss | x DDPGLoss | x eager "
          "| GFLOP per update | GFLOP/s (compiled) | share of the best matmul rate |")
    print("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|")
    modes = ("compiled", "eager", "ddpg")
    for algo in algos:
        for n in scales:
            cfg = _train_cfg([*pinned(algo), f"scenario={scenario}", f"algo={algo}", f"scenario.n_agents={n}",
                              "trainer.progress=false", "trainer.warmup_frames=1000000000",
                              "trainer.compile_env=false"])  # (the env only fills the buffers here)
            tr = Trainer(cfg, tempfile.mkdtemp())
            for _ in range(fill):
                tr.run_round()  # fills the buffers (no updates: warm-up not reached)
            learners = [(s, lr) for s in tr.sides.values() for lr in s.algo.learners.values()]
            fused = [lr.fused for _, lr in learners]
            compiled = [getattr(f, "_compiled", None) for f in fused]

            def use(mode: str, learners=learners, fused=fused, compiled=compiled) -> None:
                for (_, lr), f, c in zip(learners, fused, compiled):
                    lr.fused = None if mode == "ddpg" else f
                    if f is not None:
                        f._compiled = c if mode == "compiled" else None

            for _ in range(3):
                tr.update()  # the first one compiles
            gflop = update_gflop(tr)
            times = {m: [] for m in modes}
            for _ in range(5):
                for m in modes:
                    use(m)
                    ts = []
                    for _ in range(repeats):
                        t = time.perf_counter()
                        tr.update()
                        ts.append(time.perf_counter() - t)
                    times[m].append(statistics.median(ts))
            use("compiled")
            per = []
            for s, lr in learners:
                ts = []
                for _ in range(repeats):
                    b = s.rb.sample()
                    t = time.perf_counter()
                    lr.update(b, s.algo.peers)
                    ts.append(time.perf_counter() - t)
                per.append(f"{lr.group} {1000 * statistics.median(ts):.1f}" + ("" if lr.fused else " (DDPGLoss)"))
            dt, eager, ref = (statistics.median(times[m]) for m in modes)
            print(f"| {algo} | {n} | {1000 * dt:.1f} ({', '.join(per)}) | {1000 * eager:.1f} | {1000 * ref:.1f} | "
                  f"{ref / dt:.2f} | {eager / dt:.2f} | {gflop:.2f} | {gflop / dt:.0f} | {gflop / dt / peak:.0%} |")


def bench_decide(scenario: str = "planning", n_agents: int = 6, repeats: int = 20) -> None:
    """Cost per decision (one env step of actions for the batch) of the classical baseline (`ScriptedPolicy`,
    ``avoid=rvo`` / ``repulse``, its Hungarian assignment at step 0 excluded) and of SMADDPG's trained-policy
    shape (local actors; the global network's assignment at its assign step excluded), at B = 1 and 1024."""
    import torch

    from smaddpg_trl.envs import make_env
    from smaddpg_trl.policy import Policy, build_sides
    from smaddpg_trl.scripted import ScriptedPolicy

    torch.set_num_threads(_threads())
    print(f"# cost per decision — {scenario}, N = {n_agents}, {_threads()} threads, torch {torch.__version__}, "
          f"{time.strftime('%Y-%m-%d')}; median of {repeats} steps, ms per env step for the whole batch\n")
    print("| policy | B = 1 | B = 1024 |\n|---|---:|---:|")
    rows: dict = {}
    for B in (1, 1024):
        env = make_env(scenario, num_envs=B, n_agents=n_agents, max_agents=n_agents, seed=0)
        td = env.reset()
        for avoid in ScriptedPolicy.AVOID:
            pol = ScriptedPolicy(env, avoid=avoid)
            pol(td)  # the assignment, once
            step = td.clone()
            step["step_count"] = torch.ones_like(step["step_count"])
            ts = []
            for _ in range(repeats):
                t = time.perf_counter()
                pol(step)
                ts.append(time.perf_counter() - t)
            rows.setdefault(f"scripted, Hungarian + {avoid}", []).append(1000 * statistics.median(ts))
        cfg = _train_cfg([f"scenario={scenario}", "algo=smaddpg", f"scenario.n_agents={n_agents}",
                          f"scenario.max_agents={n_agents}", "trainer.progress=false"])
        algos, _, assign = build_sides(cfg, env, total_steps=1)
        policy = Policy(env, algos, assign, cfg)
        with torch.no_grad():
            _, targets, _ = policy.act(td.clone(), min(assign.values()), None, False)
            ts = []
            for _ in range(repeats):
                t = time.perf_counter()
                policy.act(td.clone(), -1, targets, False)
                ts.append(time.perf_counter() - t)
        rows.setdefault("SMADDPG local actors (the trained policy's per-step cost)", []).append(
            1000 * statistics.median(ts))
    for k, (a, b) in rows.items():
        print(f"| {k} | {a:.2f} | {b:.1f} |")


def bench_checkpoint(scales: list[int], repeats: int = 3) -> None:
    import shutil
    import tempfile
    from pathlib import Path

    import torch

    from smaddpg_trl.checkpoint import load_checkpoint
    from smaddpg_trl.trainer import Trainer

    torch.set_num_threads(_threads())
    print(f"# checkpoint cost — deception, SMADDPG vs DDPG, replay buffers full (algo.buffer_size), "
          f"{time.strftime('%Y-%m-%d')}; medians of {repeats}")
    print("\n| N | last.pt | replay-<episode>.pt | write (s) | resume: read + load (s) | best.pt write (s) |")
    print("|---:|---:|---:|---:|---:|---:|")
    for n in scales:
        cfg = _train_cfg(["scenario=deception", f"scenario.n_agents={n}", "trainer.updates_per_step=0",
                          "trainer.compile_env=false"])
        d = Path(tempfile.mkdtemp(dir=os.getcwd(), prefix=".bench_ckpt_"))  # on the disk a run writes to
        try:
            t = Trainer(cfg, d)
            t.run_round()
            for side in t.sides.values():  # fill to capacity by repeating the round's transitions
                rb = side.rb
                while len(rb) < rb.storage.max_size:
                    rb.extend(rb.storage[: min(len(rb), rb.storage.max_size - len(rb))].clone())
            write, read, best = [], [], []
            for _ in range(repeats):
                t0 = time.perf_counter()
                path = t.checkpoint("last.pt", replay=True)
                write.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                state = load_checkpoint(path, "cpu")
                t.load_state_dict(state)
                t.load_replay(path, state)
                read.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                t.checkpoint("best.pt")
                best.append(time.perf_counter() - t0)
            sizes = {p.name.split("-")[0]: p.stat().st_size / 2**20 for p in (d / "checkpoints").iterdir()}
            print(f"| {n} | {sizes['last.pt']:.1f} MiB | {sizes['replay']:.0f} MiB | {statistics.median(write):.2f} "
                  f"| {statistics.median(read):.2f} | {statistics.median(best):.3f} |")
        finally:
            shutil.rmtree(d, ignore_errors=True)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "_one":
        s, b, n, c = argv[1], int(argv[2]), int(argv[3]), bool(int(argv[4]))
        print(json.dumps(measure_env(s, b, n, c, layout=argv[5] if len(argv) > 5 else "reset",
                                     device=argv[6] if len(argv) > 6 else "cpu")))
        return 0
    p = argparse.ArgumentParser(prog="python -m smaddpg_trl.bench", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("what", choices=["env", "env-ab", "flight", "train", "update", "checkpoint", "decide"],
                   help="what to benchmark")
    p.add_argument("--rounds", type=int, default=None,
                   help="train: timed rounds per configuration (3); env: alternated rounds beside VMAS (5); env-ab: "
                        "5 x this many steps a block (3); update: repeats (at least 5)")
    p.add_argument("--algos", default="ddpg,maddpg,smaddpg", help="train: algorithms")
    p.add_argument("--scales", default="6,12", help="train: N values")
    p.add_argument("--updates", type=int, default=3000, help="flight: gradient updates")
    p.add_argument("--scenario", default=None, help="flight, decide: scenario (planning); env-ab: (deception)")
    p.add_argument("--against", default=None, help="env-ab: the git revision to compare this tree with")
    p.add_argument("--batch", type=int, default=1024, help="env-ab: num_envs")
    p.add_argument("--agents", type=int, default=6, help="env-ab: n_agents (= max_agents)")
    p.add_argument("--blocks", type=int, default=21, help="env-ab: alternated blocks")
    p.add_argument("--layout", choices=["reset", "clustered"], default="reset",
                   help="env-ab: the reset's layout, or every timed step from the same clustered one")
    p.add_argument("--per-agent", action="store_true", help="flight: one network per agent slot")
    p.add_argument("--assign", choices=["nearest", "random"], default="nearest", help="flight: goals")
    p.add_argument("--reward-scale", type=float, default=1.0, help="flight: reward multiplier for the learner")
    p.add_argument("--world", default="", help="flight: env overrides, e.g. r_arr=1,n_obstacles=0")
    p.add_argument("--fill", type=int, default=8, help="update: rounds of stored steps the minibatches come from")
    p.add_argument("--quick", action="store_true", help="fewer configurations")
    p.add_argument("--compile", choices=["off", "on", "both"], default="both",
                   help="env: torch.compile the step (B >= 1024 only); train: the env step compiled, eager or both")
    p.add_argument("--vmas-python", default=None, help="a Python with vmas installed, to run VMAS beside us")
    p.add_argument("--benchmarl-python", default=None,
                   help="train: a Python with benchmarl installed, to run its MADDPG at the same work beside us")
    p.add_argument("--anchor", default=None, help=f"train: path of {ANCHOR} (default: ../shared/anchors/)")
    p.add_argument("--parts", default="table,scaling,ratio,vmas", help="comma list of: table, scaling, ratio, vmas")
    p.add_argument("--device", default="cpu", help="env, env-ab: where the world runs (cpu, cuda, cuda:1, ...)")
    a = p.parse_args(argv)
    if a.rounds is not None and a.rounds < 1:
        p.error(f"--rounds must be >= 1, got {a.rounds}")
    if a.rounds is None:
        a.rounds = 5 if a.what == "env" else 3
    if a.what in ("env", "env-ab"):
        why = device_unavailable(a.device)
        if why:
            p.error(f"--device: {why}")
    parts = tuple(x.strip() for x in a.parts.split(","))
    bad = set(parts) - {"table", "scaling", "ratio", "vmas"}
    if bad:
        p.error(f"--parts takes table, scaling, ratio, vmas; got {sorted(bad)}")
    if a.what == "train":
        from smaddpg_trl.algos import ALGOS

        algos = [x for x in a.algos.split(",") if x]
        if set(algos) - set(ALGOS) or a.rounds < 1:
            p.error(f"--algos takes {sorted(ALGOS)}, --rounds >= 1")
        anchor = a.anchor or os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "shared", "anchors",
                                          ANCHOR)
        if a.benchmarl_python and not os.path.exists(anchor):
            p.error(f"--anchor: {anchor} does not exist (the BenchMARL script of ../shared/anchors/)")
        modes = {"on": (True,), "off": (False,), "both": (True, False)}[a.compile]
        bench_train(algos, [int(x) for x in a.scales.split(",")], a.rounds, benchmarl_python=a.benchmarl_python,
                    anchor=anchor, env_modes=modes)
        return 0
    if a.what == "update":
        if a.fill < 1:
            p.error(f"--fill must be >= 1, got {a.fill}")
        bench_update([x for x in a.algos.split(",") if x], [int(x) for x in a.scales.split(",")], max(a.rounds, 5),
                     fill=a.fill)
        return 0
    if a.what == "env-ab":
        from smaddpg_trl.cli import UserError

        if not a.against:
            p.error("env-ab needs --against REV (a git revision, e.g. HEAD~1)")
        if a.batch < 1 or a.agents < 1 or a.blocks < 2 or a.rounds < 1:
            p.error(f"--batch and --agents must be >= 1, --blocks >= 2, --rounds >= 1; got {a.batch}, {a.agents}, "
                    f"{a.blocks}, {a.rounds}")
        modes = {"on": (True,), "off": (False,), "both": (True, False)}[a.compile]
        try:
            bench_env_ab(a.against, a.scenario or "deception", a.batch, a.agents, modes, a.blocks, 5 * a.rounds,
                         a.layout, a.device)
        except UserError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
        return 0
    if a.what == "decide":
        bench_decide(a.scenario or "planning")
        return 0
    if a.what == "checkpoint":
        bench_checkpoint([int(x) for x in a.scales.split(",")])
        return 0
    if a.what == "flight":
        if a.updates < 1:
            p.error(f"--updates must be >= 1, got {a.updates}")
        from smaddpg_trl.cli import UserError, parse_world

        try:
            world = parse_world(a.world, "--world")
        except UserError as e:
            p.error(str(e))
        bench_flight(a.updates, a.scenario or "planning", a.per_agent, a.assign, a.reward_scale, world)
        return 0
    bench_env(a.quick, a.compile, a.vmas_python, parts, a.device, a.rounds)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
