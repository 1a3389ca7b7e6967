"""Where the compiled env step's time goes, loop by loop (a profiling tool, not a benchmark of record).

    python experiments/kernel_loops.py [scenario] [B] [N] [threads] [--twice]

The compiled step (`make_env(..., compile=True)`) is one Inductor C++ kernel of ~90 OpenMP loops, which
`torch.profiler` sees as a single call. This compiles the step into a fresh Inductor cache, copies the generated
module with a timestamp (after a barrier) before every ``#pragma omp for``, loads the copy and calls it on the inputs
the env's own graph received (captured from a real step), and prints each loop's share, the slowest first, with its
line in the generated file (compiled for 2 threads or more, run at ``threads``). ``--twice`` runs every loop a second
time right after the first (the copy times the same work on memory the first run just touched; a loop that updates a
buffer in place updates it twice, so the outputs of that run are not the step's): the difference is what writing and
reading cold buffers costs. Why hand-written: no profiler splits an Inductor CPU kernel below the kernel.

Measured with it (README "World speed", session 25): at B = 1024, N = 6 deception, one thread, no loop above ~8% of
the kernel; ``--twice`` 14.75 ms the first time against 12.15 ms again (cold buffers: ~18%).
"""

from __future__ import annotations

import ctypes
import os
import sys
import tempfile
import time

os.environ["TORCHINDUCTOR_CACHE_DIR"] = tempfile.mkdtemp(prefix="kernel_loops_")  # a fresh compile: its source

import torch  # noqa: E402
from torch._inductor import output_code  # noqa: E402

from smaddpg_trl.envs import make_env  # noqa: E402

SLOTS = 1024  # stamps the C side keeps a call: a kernel with more loops (x 2 with --twice) is refused
PROLOGUE = """#include <chrono>
static long long kl_t[@SLOTS@]; static int kl_k; static double kl_acc[@SLOTS@]; static long kl_calls; static int kl_n;
static inline long long kl_now() { return std::chrono::steady_clock::now().time_since_epoch().count(); }
extern "C" void kl_dump(double* o, long* n, int* nl) {
  for (int i = 0; i < @SLOTS@; i++) { o[i] = kl_acc[i]; kl_acc[i] = 0; } *n = kl_calls; kl_calls = 0; *nl = kl_n; }
""".replace("@SLOTS@", str(SLOTS))


def capture(scenario: str, B: int, N: int) -> tuple[str, list]:
    """Compile the step, run it, and return the generated module's path and one real call's inputs."""
    env = make_env(scenario, num_envs=B, n_agents=N, max_agents=N, compile=True, seed=0)
    td, act = env.reset(), env.full_action_spec.rand()
    for _ in range(40):
        td = env.step(td.update(act))["next"]
    seen: dict = {}
    orig = output_code.CompiledFxGraph.__call__

    def spy(self, inputs):
        seen["inputs"] = list(inputs)
        return orig(self, inputs)

    output_code.CompiledFxGraph.__call__ = spy
    try:
        env.step(td.update(act))
    finally:
        output_code.CompiledFxGraph.__call__ = orig
    root = os.environ["TORCHINDUCTOR_CACHE_DIR"]
    mods = [os.path.join(d, f) for d, _, fs in os.walk(root) for f in fs if f.endswith(".py")]
    mods = [p for p in mods if "inductor_entry" in open(p).read()]
    return max(mods, key=os.path.getsize), seen["inputs"]


def instrument(text: str, twice: bool) -> tuple[str, list[int]]:
    lines = text.split("\n")
    pragmas = [i for i, line in enumerate(lines) if "#pragma omp for" in line]
    original = [i + 1 for i in pragmas]  # each loop's line in the generated module
    if (2 if twice else 1) * len(pragmas) + 2 > SLOTS:
        raise SystemExit(f"kernel_loops: {len(pragmas)} loops are more than the {SLOTS} stamps it keeps allow")
    if twice:  # each loop's block, from the "{" above its pragma to the matching "}", a second time
        for p in reversed(pragmas):
            depth, j = 0, p - 1
            while True:
                depth += lines[j].count("{") - lines[j].count("}")
                if depth == 0 and j > p - 1:
                    break
                j += 1
            lines[j + 1 : j + 1] = lines[p - 1 : j + 1]
    out, n_timed, closed = [], 0, False
    for line in lines:
        pad = line[: len(line) - len(line.lstrip())]
        if "#pragma omp for" in line:
            out += [pad + "#pragma omp barrier", pad + "if (omp_get_thread_num() == 0) { kl_t[kl_k++] = kl_now(); }"]
            n_timed += 1
        if "inductor_cpu_integer_div_error_flag = nullptr;" in line and n_timed and not closed:
            out.append(pad + "kl_t[kl_k++] = kl_now(); for (int i = 0; i + 1 < kl_k; i++) kl_acc[i] += kl_t[i + 1]"
                       " - kl_t[i]; kl_n = kl_k - 1; kl_calls++;")
            closed = True
        out.append(line)
    text = "\n".join(out)
    text = text.replace("#include <torch/csrc/inductor/cpp_wrapper/cpu.h>",
                        "#include <torch/csrc/inductor/cpp_wrapper/cpu.h>\n" + PROLOGUE, 1)
    start = "    std::atomic<int> inductor_cpu_integer_div_error{0};"
    if start not in text:
        raise SystemExit("kernel_loops: the generated kernel's layout is not the one this tool knows")
    return text.replace(start, start + "\n    kl_k = 0; kl_t[kl_k++] = kl_now();", 1), original


def main() -> None:
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    scenario, B, N, threads = (args + ["deception", "1024", "6", "1"][len(args):])[:4]
    B, N, threads = int(B), int(N), int(threads)
    torch.set_num_threads(max(threads, 2))  # (compiled for one thread, the kernel has no OpenMP loops to find)
    path, inputs = capture(scenario, B, N)
    torch.set_num_threads(threads)
    text, where = instrument(open(path).read(), "--twice" in sys.argv)
    ns: dict = {}
    exec(compile(text, "kernel_loops_instrumented", "exec"), ns)  # the generated module of our own compile
    for _ in range(20):
        ns["call"](list(inputs))
    maps = {m.split()[-1] for m in open("/proc/self/maps").read().splitlines() if m.endswith(".so")}
    dump = next(f for f in (_symbol(p, "kl_dump") for p in maps if "kernel_loops_" in p) if f is not None)
    acc, n, nl = (ctypes.c_double * SLOTS)(), ctypes.c_long(), ctypes.c_int()
    dump(acc, ctypes.byref(n), ctypes.byref(nl))
    calls = 200
    t0 = time.perf_counter()
    for _ in range(calls):
        ns["call"](list(inputs))
    wall = (time.perf_counter() - t0) / calls * 1e3
    dump(acc, ctypes.byref(n), ctypes.byref(nl))
    # interval 0: from the kernel's start to its first loop; interval i: loop i - 1 (to the next loop's barrier)
    prologue, us = acc[0] / n.value / 1e3, [acc[i] / n.value / 1e3 for i in range(1, nl.value)]
    copies = 2 if "--twice" in sys.argv else 1
    if len(us) != copies * len(where):
        raise SystemExit(f"kernel_loops: {len(us)} loops ran, {copies * len(where)} were instrumented")
    print(f"# {scenario} B={B} N={N}, {threads} thread(s): {len(us)} timed loops, kernel {sum(us) / 1e3:.2f} ms a call "
          f"(wall {wall:.2f}; before the first loop {prologue:.1f} us); generated module {path}")
    if "--twice" in sys.argv:
        first, second = us[0::2], us[1::2]
        print(f"# first runs {sum(first) / 1e3:.2f} ms, the same loops again right after {sum(second) / 1e3:.2f} ms")
        rows = sorted(zip(first, second, where), reverse=True)
        print("| first, us | again, us | line |\n|---:|---:|---:|")
        for f, s, line in rows[:25]:
            print(f"| {f:.1f} | {s:.1f} | {line} |")
        return
    print("| us a call | share | line |\n|---:|---:|---:|")
    for t, line in sorted(zip(us, where), reverse=True)[:25]:
        print(f"| {t:.1f} | {t / sum(us):.1%} | {line} |")


def _symbol(path: str, name: str):
    """``name`` from the shared library at ``path``, or None (another library, or not loadable)."""
    try:
        return getattr(ctypes.CDLL(path), name)
    except (AttributeError, OSError):
        return None


if __name__ == "__main__":
    main()
